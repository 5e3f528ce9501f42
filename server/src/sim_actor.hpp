#pragma once
// One simulation as an actor on its own strand of the worker pool. Requests become jobs
// (sim_methods.cpp), run one at a time in arrival order; a job that advances time (sim.step,
// scenario.run) works for at most one work slice per turn and then lets other strands use the
// thread. A background run (sim.run) takes turns with the queued jobs, so sim.state, sim.command
// and sim.pause answer while it goes. Time only ever advances whole pieces of samples (or to a
// request's end) per Simulation::advance_to call, so slicing never changes a result.
#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>

#include "log_file.hpp"
#include "memory_budget.hpp"
#include "pieces.hpp"
#include "reply.hpp"
#include "run_pacer.hpp"
#include "subscriptions.hpp"
#include "twomr/protocol/errors.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/scenario/sim_log.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::server {

struct ServerCore;
class Session;

// The newest checkpoints a simulation's log keeps in memory (SimLog::bound_memory); older ones
// thin out with age: about 70 checkpoints for a day-old simulation at 60 s (0.6 MB for 10 robots),
// and a fork up to 16 intervals back replays at most one interval, further back at most about an
// eighth of the way.
inline constexpr std::size_t kRecentCheckpoints = 16;
// What an advance can add to the log before thinning (it thins as each checkpoint comes).
inline constexpr std::size_t kCheckpointsPerAdvanceAllowance = 2 * kRecentCheckpoints;

class SimActor : public std::enable_shared_from_this<SimActor> {
 public:
  using Strand = boost::asio::strand<boost::asio::thread_pool::executor_type>;
  // One request's work: true when finished; false to be called again on a later turn.
  using Job = std::function<bool()>;
  enum class Progress { more, done, failed };

  // `records`: the simulation keeps its samples (its charge grows with them). `charge` is what
  // creating it took from the memory budget.
  SimActor(ServerCore& core, std::string id, std::unique_ptr<sim::Simulation> simulation, bool records,
           MemoryBudget::Charge charge);
  ~SimActor();
  SimActor(const SimActor&) = delete;
  SimActor& operator=(const SimActor&) = delete;

  const std::string& id() const { return id_; }
  const std::string& name() const { return name_; }
  const std::vector<std::string>& robot_ids() const { return robot_ids_; }
  // Lock-free views for sim.list and server.info (never wait behind a long step).
  double t() const { return t_.load(); }
  bool running() const { return running_.load(); }
  bool stepping() const { return stepping_.load(); }  // a sim.step is part way
  ServerCore& core() const { return core_; }

  // Any thread: queues a job on the strand.
  void enqueue(Job job);
  // Any thread: queues a job that interrupts the steps before it (sim.pause, sim.destroy): from
  // its arrival on the strand until it runs, interrupt_pending() is true, so a step part way (or
  // queued before it) answers at its next slice with the t it reached.
  void enqueue_interrupting(Job job);
  void stop_run();  // server shutdown: the run ends as if paused

  // ---- The rest is for jobs, on the strand. ----
  sim::Simulation& simulation() { return *sim_; }
  bool destroyed() const { return destroyed_; }
  bool alive(const Reply& reply);  // false (and answers -32001) once destroyed
  bool run_active() const { return run_.active; }
  bool interrupt_pending() const { return pending_interrupts_ > 0; }
  // A step job says it is part way (reset when its job ends).
  void set_stepping() { stepping_.store(true); }
  // The -32006 error if reaching t_end_s would take the memory budget past its end (for the
  // samples the window holds then), or, with whole_history (an answer that carries every sample,
  // as scenario.run's), would record more than max_samples robot-samples; otherwise the budget
  // now holds what reaching it needs.
  std::optional<protocol::RpcError> admit(double t_end_s, bool whole_history = false);
  // Advances towards t_end_s (absolute) for at most one work slice.
  Progress advance_slice(double t_end_s, std::optional<protocol::RpcError>& error);
  // sim.run: starts the run the next turns advance; its starter hears sim.finished.
  void start_run(double rate, double until_s, std::weak_ptr<Session> starter);
  void finish_run(protocol::FinishReason reason, const protocol::RpcError* error = nullptr);
  Subscriptions& subscriptions() { return subscriptions_; }
  // sim.destroy: ends the run and the subscriptions, leaves the registry, frees the simulation
  // and its share of the memory budget now (queued requests are then refused with -32001).
  void destroy();

  // ---- Durability (docs/protocol.md "Durability"). ----
  // Before the actor is shared: its log (which then hears the simulation's checkpoints, and is
  // kept bounded: SimLog::bound_memory) and the log's file in the state directory, if any, which
  // holds what the log does not mark unwritten.
  void keep_log(sim::SimLog log, std::unique_ptr<LogFile> file);
  // sim.command: the -32006 error if the log's record of one more command would take the memory
  // budget past its end; otherwise the charge holds it.
  std::optional<protocol::RpcError> admit_command();
  sim::SimLog* log() { return log_ ? &*log_ : nullptr; }
  // Records the advance not yet recorded and writes what the file lacks, fsynced: called before
  // the answer to every request that changed the simulation. Throws std::runtime_error on I/O.
  void sync_log();
  // Before a change that is not an advance (a command): the advances so far come first.
  void before_change();
  // With a state directory: writes the whole log to a new file there (fsynced) and keeps it.
  void persist_log();

 private:
  void schedule();
  void turn();
  bool run_ready() const { return run_.active && !pacer_.waiting(); }
  void run_slice();
  // Advances `samples` sample intervals (at most to limit_s) in one Simulation::advance_to call;
  // false if time could not move.
  bool advance_piece(double limit_s, int samples = 1);
  std::optional<protocol::RpcError> over_sample_limit(double t_end_s) const;
  std::optional<protocol::RpcError> over_memory_budget(double t_end_s);
  void publish_time();

  ServerCore& core_;
  const std::string id_;
  const std::string name_;
  const std::vector<std::string> robot_ids_;
  const bool records_;
  Strand strand_;
  std::atomic<double> t_{0.0};
  std::atomic<bool> running_{false};
  std::atomic<bool> stepping_{false};

  // Strand only from here on.
  std::unique_ptr<sim::Simulation> sim_;
  MemoryBudget::Charge charge_;
  bool destroyed_ = false;
  std::deque<Job> jobs_;
  bool turn_scheduled_ = false;
  bool last_turn_was_run_ = false;
  int pending_interrupts_ = 0;  // interrupting jobs queued and not yet run
  PieceSizer pieces_;

  struct Run {
    bool active = false;
    std::weak_ptr<Session> starter;
    double until_s = std::numeric_limits<double>::infinity();
  };
  Run run_;
  RunPacer pacer_;
  Subscriptions subscriptions_;

  std::optional<sim::SimLog> log_;
  std::unique_ptr<LogFile> file_;
  // The bytes the charge holds for the log beyond its samples and robots: the log as it is, plus
  // the records an advance to t_end_s can add (its checkpoints, at most the bound's, and itself).
  std::size_t log_allowance(double t_end_s, std::size_t more_bytes = 0) const;
  // Grows the charge to the window's samples at t_end_s plus the log allowance.
  std::optional<protocol::RpcError> charge_for(double t_end_s, std::size_t more_log_bytes);
  std::chrono::steady_clock::time_point last_sync_{};
  // The log's guarantee: a run's progress reaches the file at least this often.
  static constexpr std::chrono::milliseconds kRunSyncEvery{500};
};

}  // namespace twomr::server
