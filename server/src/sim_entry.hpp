#pragma once
// One simulation as an actor on its own strand of the worker pool. Requests become jobs, run one
// at a time in arrival order; a job that advances time (sim.step, scenario.run) works for at most
// one work slice per turn and then lets other strands use the thread. A background run (sim.run)
// takes turns with the queued jobs, so sim.state, sim.command and sim.pause answer while it goes.
// Time only ever advances one sample interval (or to a request's end) per Simulation::advance_to
// call, which is how the simulation integrates anyway, so slicing never changes a result.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>

#include "reply.hpp"
#include "twomr/protocol/requests.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::server {

struct ServerCore;
class Session;

class SimEntry : public std::enable_shared_from_this<SimEntry> {
 public:
  using Strand = boost::asio::strand<boost::asio::thread_pool::executor_type>;

  SimEntry(ServerCore& core, std::string id, std::unique_ptr<sim::Simulation> simulation);
  ~SimEntry();
  SimEntry(const SimEntry&) = delete;
  SimEntry& operator=(const SimEntry&) = delete;

  const std::string& id() const { return id_; }
  const std::string& name() const { return name_; }
  const std::vector<std::string>& robot_ids() const { return robot_ids_; }
  // Lock-free views for sim.list and server.info (never wait behind a long step).
  double t() const { return t_.load(); }
  bool running() const { return running_.load(); }

  void step(protocol::SimStepParams params, Reply reply);
  void run(protocol::SimRunParams params, Reply reply);
  void pause(Reply reply);
  void command(protocol::SimCommandParams params, Reply reply);
  void state(protocol::SimStateParams params, Reply reply);
  void trajectory(protocol::SimTrajectoryParams params, Reply reply);
  void render(protocol::SimRenderParams params, Reply reply);
  void subscribe(double every_s, Reply reply);
  void unsubscribe(std::string subscription);
  void destroy(Reply reply);
  void stop_run();  // server shutdown: the run ends as if paused

  // Runs fn on the strand, in order with the requests, with the simulation (for work that needs
  // a consistent view, such as a picture). Answers -32001 if the simulation was destroyed.
  void inspect(std::function<void(sim::Simulation&)> fn, Reply reply);
  // Advances to t_end_s (absolute), slice by slice, then calls done on the strand with the
  // simulation and the error that stopped it, if any (scenario.run).
  void advance_then(double t_end_s, std::function<void(sim::Simulation&, const protocol::RpcError*)> done);

 private:
  using Job = std::function<bool()>;  // true when finished; false: call again on a later turn
  enum class Progress { more, done, failed };

  void enqueue(Job job);
  void schedule();
  void turn();
  bool run_ready() const { return run_.active && !run_.waiting; }
  void run_slice();
  Progress advance_slice(double t_end_s, std::optional<protocol::RpcError>& error);
  // Advances `samples` sample intervals (at most to limit_s) in one Simulation::advance_to call;
  // false if time could not move.
  bool advance_piece(double limit_s, int samples = 1);
  // The samples the next piece may take: as many as last took a quarter of a work slice, at most
  // kMaxPieceSamples; one while a subscription needs every sample.
  int piece_samples() const;
  double piece_end(int samples) const;  // the sample `samples` intervals after now
  void emit_subscriptions();
  void finish_run(protocol::FinishReason reason, const protocol::RpcError* error = nullptr);
  bool alive(const Reply& reply);  // answers -32001 when destroyed
  // The -32006 error if reaching t_end_s would record more than max_samples robot-samples.
  std::optional<protocol::RpcError> over_sample_limit(double t_end_s) const;
  void publish_time();

  ServerCore& core_;
  const std::string id_;
  const std::string name_;
  const std::vector<std::string> robot_ids_;
  Strand strand_;
  std::atomic<double> t_{0.0};
  std::atomic<bool> running_{false};

  // Strand only from here on.
  std::unique_ptr<sim::Simulation> sim_;
  bool destroyed_ = false;
  std::deque<Job> jobs_;
  bool turn_scheduled_ = false;
  bool last_turn_was_run_ = false;
  double sample_wall_s_ = 0;  // wall time per sample of the last piece (0: none measured yet)

  struct Run {
    bool active = false;
    std::uint64_t generation = 0;
    std::weak_ptr<Session> starter;
    double rate = 0;  // sim s per wall s; 0 = as fast as possible
    double until_s = std::numeric_limits<double>::infinity();
    double t_start_s = 0;
    std::chrono::steady_clock::time_point wall_start;
    bool waiting = false;  // for the pacing timer
  };
  Run run_;
  boost::asio::steady_timer pace_timer_;

  struct Subscription {
    std::string id;
    std::weak_ptr<Session> session;
    double every_s = 0;
    double next_k = 1;  // the next multiple of every_s to report
  };
  std::vector<Subscription> subscriptions_;
};

}  // namespace twomr::server
