#include "sim_actor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <boost/asio/post.hpp>

#include "core.hpp"
#include "session.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/server/rpc_errors.hpp"
#include "twomr/core/format.hpp"

namespace twomr::server {

namespace asio = boost::asio;
using protocol::ErrorCode;
using protocol::RpcError;
using sim::format_number;
// Work slices measure integration (CPU work), not the paced wall clock: see clock.hpp.
using WorkClock = std::chrono::steady_clock;

namespace {

// Samples a simulation has recorded once it reaches t_end_s (sample 0 included).
double samples_at(double t_end_s, double sample_dt_s) { return std::floor(t_end_s / sample_dt_s) + 1; }

}  // namespace

SimActor::SimActor(ServerCore& core, std::string id, std::unique_ptr<sim::Simulation> simulation, bool records,
                   MemoryBudget::Charge charge)
    : core_(core),
      id_(std::move(id)),
      name_(simulation->name()),
      robot_ids_(simulation->robot_ids()),
      records_(records),
      strand_(asio::make_strand(core.workers.get_executor())),
      t_(simulation->t()),
      sim_(std::move(simulation)),
      charge_(std::move(charge)),
      pieces_(core.config.work_slice),
      pacer_(*core.clock, strand_) {
  // max_samples is the size of the window of latest samples the simulation keeps (at least one
  // sample per robot); older samples are dropped as it goes, so a run can go on for days.
  if (records_ && !robot_ids_.empty()) {
    sim_->keep_latest_samples(std::max<std::size_t>(1, core.config.limits.max_samples / robot_ids_.size()));
  }
}

SimActor::~SimActor() = default;

void SimActor::enqueue(Job job) {
  asio::post(strand_, [self = shared_from_this(), job = std::move(job)]() mutable {
    self->jobs_.push_back(std::move(job));
    self->schedule();
  });
}

void SimActor::enqueue_interrupting(Job job) {
  asio::post(strand_, [self = shared_from_this(), job = std::move(job)]() mutable {
    ++self->pending_interrupts_;
    self->jobs_.push_back([self = self.get(), job = std::move(job), counted = true]() mutable -> bool {
      if (counted) {
        counted = false;
        --self->pending_interrupts_;
      }
      return job();
    });
    self->schedule();
  });
}

void SimActor::schedule() {
  if (turn_scheduled_ || (jobs_.empty() && !run_ready())) return;
  turn_scheduled_ = true;
  // Through the pool's queue (not a loop here): other simulations' turns run in between.
  asio::post(strand_, [self = shared_from_this()] { self->turn(); });
}

void SimActor::turn() {
  turn_scheduled_ = false;
  if (run_ready() && (jobs_.empty() || !last_turn_was_run_)) {
    last_turn_was_run_ = true;
    run_slice();
  } else if (!jobs_.empty()) {
    last_turn_was_run_ = false;
    bool finished = true;
    try {
      finished = jobs_.front()();
    } catch (const std::exception& e) {
      core_.log.line("simulation " + id_ + ": job failed: " + e.what());
    }
    if (finished) {
      jobs_.pop_front();  // an unanswered Reply answers -32603 as it goes
      stepping_.store(false);  // jobs run one at a time: no step is part way any more
    }
  }
  schedule();
}

void SimActor::publish_time() { t_.store(sim_ ? sim_->t() : t_.load()); }

bool SimActor::alive(const Reply& reply) {
  if (!destroyed_) return true;
  reply.error(protocol::unknown_simulation(id_));
  return false;
}

std::optional<RpcError> SimActor::over_sample_limit(double t_end_s) const {
  if (!records_) return std::nullopt;  // nothing is kept, nothing can be asked for
  const double samples = samples_at(t_end_s, sim_->sample_dt()) * static_cast<double>(robot_ids_.size());
  if (samples <= static_cast<double>(core_.config.limits.max_samples)) return std::nullopt;
  return protocol::limit_exceeded("max_samples", "reaching t = " + format_number(t_end_s) + " s would record " +
                                                     format_number(samples) +
                                                     " robot-samples; the limit per simulation is " +
                                                     std::to_string(core_.config.limits.max_samples));
}

std::size_t SimActor::log_allowance(double t_end_s, std::size_t more_bytes) const {
  if (!log_) return 0;
  std::size_t checkpoints = 0;
  const double interval = sim_->checkpoint_interval();
  if (sim_->checkpoint_every() > 0 && log_->checkpoint_record_bytes() > 0) {
    const double crossed = std::floor(t_end_s / interval) - std::floor(sim_->t() / interval) + 1;
    checkpoints = static_cast<std::size_t>(std::clamp(crossed, 0.0, static_cast<double>(kCheckpointsPerAdvanceAllowance)));
  } else if (sim_->checkpoint_every() > 0) {
    // Before the first checkpoint its size is not known: about a kilobyte per robot.
    checkpoints = 1;
  }
  const std::size_t checkpoint_bytes = std::max(log_->checkpoint_record_bytes(), 1024 * robot_ids_.size());
  constexpr std::size_t kAdvanceRecordBytes = 512;  // with the robots' hashes: checked by the log test
  return log_->memory_bytes() + checkpoints * checkpoint_bytes + kAdvanceRecordBytes + 32 * robot_ids_.size() +
         more_bytes;
}

std::optional<RpcError> SimActor::over_memory_budget(double t_end_s) { return charge_for(t_end_s, 0); }

std::optional<RpcError> SimActor::admit_command() {
  // A command record is under 100 bytes but for a path, whose waypoints are its own.
  constexpr std::size_t kCommandRecordBytes = 4096;
  return charge_for(sim_->t(), kCommandRecordBytes);
}

std::optional<RpcError> SimActor::charge_for(double t_end_s, std::size_t more_log_bytes) {
  // What the window holds at most, not the whole history: older samples are dropped. A
  // simulation that records nothing holds what its creation took.
  const double samples = !records_ ? 0.0 :
      std::min(samples_at(t_end_s, sim_->sample_dt()), static_cast<double>(sim_->max_samples_held()));
  const double limit = static_cast<double>(std::numeric_limits<std::size_t>::max() / 2);
  const std::size_t needed =
      (records_ ? estimated_bytes(robot_ids_.size(), samples < limit ? static_cast<std::size_t>(samples)
                                                                      : static_cast<std::size_t>(limit))
                : charge_.bytes()) +
      log_allowance(t_end_s, more_log_bytes);
  if (needed <= charge_.bytes()) return std::nullopt;
  try {
    charge_.grow_to(needed, "simulation " + id_ + " at t = " + format_number(t_end_s) + " s");
  } catch (const RpcError& e) {
    return e;
  }
  return std::nullopt;
}

std::optional<RpcError> SimActor::admit(double t_end_s, bool whole_history) {
  if (whole_history) {
    if (auto over = over_sample_limit(t_end_s)) return over;
  }
  return over_memory_budget(t_end_s);
}

bool SimActor::advance_piece(double limit_s, int samples) {
  const double before = sim_->t();
  const auto start = WorkClock::now();
  const double target = std::min(piece_end(*sim_, samples), limit_s);
  try {
    sim_->advance_to(target);
  } catch (const sim::SolverError&) {
    // The simulation is back at its last good sample: a replay must fail there too.
    if (log_) log_->advanced(*sim_, target, true);
    throw;
  }
  if (log_) log_->advanced(*sim_, target, false);
  pieces_.measured(std::chrono::duration<double>(WorkClock::now() - start).count(), samples);
  publish_time();
  subscriptions_.emit(id_, *sim_);
  return sim_->t() > before;
}

SimActor::Progress SimActor::advance_slice(double t_end_s, std::optional<RpcError>& error) {
  const auto deadline = WorkClock::now() + core_.config.work_slice;
  try {
    while (sim_->t() < t_end_s) {
      if (core_.stopping.load()) {
        error.emplace(ErrorCode::internal_error, "server shutting down", nlohmann::json{{"t", sim_->t()}});
        return Progress::failed;
      }
      if (!advance_piece(t_end_s, pieces_.samples(!subscriptions_.empty()))) break;  // within round-off of the end
      if (WorkClock::now() >= deadline && sim_->t() < t_end_s) return Progress::more;
    }
    return Progress::done;
  } catch (...) {
    publish_time();
    error.emplace(current_rpc_error({.input_field = "dt", .t_s = sim_->t()}));
  }
  publish_time();
  return Progress::failed;
}

void SimActor::start_run(double rate, double until_s, std::weak_ptr<Session> starter) {
  run_.active = true;
  run_.starter = std::move(starter);
  run_.until_s = until_s;
  pacer_.start(rate, sim_->t());
  running_.store(true);
}

void SimActor::finish_run(protocol::FinishReason reason, const RpcError* error) {
  if (!run_.active) return;
  run_.active = false;
  pacer_.stop();
  try {
    sync_log();  // where the run ended is on disk before anyone hears of it
  } catch (const std::exception& e) {
    core_.log.line("simulation " + id_ + ": " + e.what());
  }
  if (auto starter = run_.starter.lock()) {
    starter->send_event(protocol::serialize_notification(
        "sim.finished", protocol::finished_notification(id_, sim_ ? sim_->t() : t(), reason, error)));
  }
  // Only now: shutdown waits for running() to drop before it closes connections, and the
  // starter's sim.finished must be queued by then.
  running_.store(false);
  if (error) core_.log.line("simulation " + id_ + ": run ended with error " +
                            std::to_string(static_cast<int>(error->code())) + ": " + error->what());
}

void SimActor::run_slice() {
  const auto deadline = WorkClock::now() + core_.config.work_slice;
  while (true) {
    if (core_.stopping.load()) return finish_run(protocol::FinishReason::paused);
    const double t = sim_->t();
    if (t >= run_.until_s) return finish_run(protocol::FinishReason::done);
    if (pacer_.paced()) {
      const double next = std::min(sim_->next_sample_time(t), run_.until_s);
      if (!pacer_.due(t, next, [self = shared_from_this()] { self->schedule(); })) return;
    }
    // Paced runs take one sample at a time (the pacing above is per sample); so does a run
    // whose next piece would pass the memory budget, which then stops at the last sample it
    // holds. Once the window is full the charge no longer grows, so only a budget too small for
    // the window itself stops a run without an end.
    int samples = pacer_.paced() ? 1 : pieces_.samples(!subscriptions_.empty());
    if (samples > 1 && admit(std::min(piece_end(*sim_, samples), run_.until_s))) samples = 1;
    if (auto over = admit(sim_->next_sample_time(t))) {  // an open-ended run
      return finish_run(protocol::FinishReason::error, &*over);
    }
    try {
      if (!advance_piece(run_.until_s, samples)) return finish_run(protocol::FinishReason::done);
    } catch (...) {
      publish_time();
      const RpcError error = current_rpc_error({.input_field = "", .t_s = sim_->t()});
      return finish_run(protocol::FinishReason::error, &error);
    }
    if (file_ && WorkClock::now() - last_sync_ >= kRunSyncEvery) {
      try {
        sync_log();
      } catch (const std::exception& e) {
        core_.log.line("simulation " + id_ + ": " + e.what());
      }
    }
    if (WorkClock::now() >= deadline) return;  // the next turn goes on; queued requests come first
  }
}

void SimActor::stop_run() {
  enqueue([this]() -> bool {
    if (!destroyed_) finish_run(protocol::FinishReason::paused);
    return true;
  });
}

void SimActor::destroy() {
  finish_run(protocol::FinishReason::destroyed);
  if (file_) {
    try {
      file_->remove();
    } catch (const std::exception& e) {
      core_.log.line("simulation " + id_ + ": " + e.what());
    }
    file_.reset();
  }
  if (sim_) sim_->on_checkpoint({});
  log_.reset();
  destroyed_ = true;
  subscriptions_.end_all();
  core_.registry.remove(id_);
  publish_time();
  sim_.reset();  // the memory goes now, not when the last queued request has been refused
  charge_.release();
}

void SimActor::keep_log(sim::SimLog log, std::unique_ptr<LogFile> file) {
  log_.emplace(std::move(log));
  log_->bound_memory(kRecentCheckpoints);
  log_->attach(*sim_);
  file_ = std::move(file);
  last_sync_ = WorkClock::now();
}

void SimActor::persist_log() {
  if (!log_ || !core_.config.state_dir) return;
  file_ = std::make_unique<LogFile>(*core_.config.state_dir + "/" + id_ + ".log", true);
  log_->mark_unwritten();
  sync_log();
}

void SimActor::before_change() {
  if (log_ && sim_) log_->flush(*sim_);
}

void SimActor::sync_log() {
  if (!log_ || !sim_) return;
  log_->flush(*sim_);
  if (file_ && log_->unwritten_from() < log_->lines().size()) {
    file_->append(log_->lines(), log_->unwritten_from());
    log_->mark_written();
  }
  last_sync_ = WorkClock::now();
}

}  // namespace twomr::server
