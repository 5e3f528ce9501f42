#include "sim_entry.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <boost/asio/post.hpp>

#include "core.hpp"
#include "pictures.hpp"
#include "session.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/core/errors.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::server {

namespace asio = boost::asio;
using protocol::ErrorCode;
using protocol::RpcError;
using Clock = std::chrono::steady_clock;

namespace {

// Where "dropped":N, goes in a serialised sim.state notification: just inside its params object.
const std::size_t kStateInsertAt = std::strlen(R"({"jsonrpc":"2.0","method":"sim.state","params":{)");

RpcError unknown_simulation(const std::string& id) {
  return RpcError(ErrorCode::unknown_simulation, "unknown simulation '" + id + "'", "sim");
}

RpcError unknown_robot(const std::string& id) {
  return RpcError(ErrorCode::unknown_robot, "unknown robot '" + id + "'", "robot");
}

RpcError solver_failure(const sim::SolverError& e, double t_s) {
  return RpcError(ErrorCode::solver_failure, e.what(), nlohmann::json{{"t", t_s}});
}

RpcError from_input_error(const sim::InputError& e, const std::string& fallback) {
  return RpcError(ErrorCode::invalid_params, e.what(), e.field().empty() ? fallback : e.field());
}

// Multiples of every_s are compared with a little slack, so that 3 * 0.1 counts as reached at the
// sample time 0.3.
double slack(double every_s) { return 1e-9 * every_s; }

double first_multiple_after(double t_s, double every_s) { return std::floor(t_s / every_s + 1e-9) + 1; }

std::string format_number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", x);
  return text;
}

}  // namespace

SimEntry::SimEntry(ServerCore& core, std::string id, std::unique_ptr<sim::Simulation> simulation)
    : core_(core),
      id_(std::move(id)),
      name_(simulation->name()),
      robot_ids_(simulation->robot_ids()),
      strand_(asio::make_strand(core.workers.get_executor())),
      t_(simulation->t()),
      sim_(std::move(simulation)),
      pace_timer_(strand_) {}

SimEntry::~SimEntry() = default;

void SimEntry::enqueue(Job job) {
  asio::post(strand_, [self = shared_from_this(), job = std::move(job)]() mutable {
    self->jobs_.push_back(std::move(job));
    self->schedule();
  });
}

void SimEntry::schedule() {
  if (turn_scheduled_ || (jobs_.empty() && !run_ready())) return;
  turn_scheduled_ = true;
  // Through the pool's queue (not a loop here): other simulations' turns run in between.
  asio::post(strand_, [self = shared_from_this()] { self->turn(); });
}

void SimEntry::turn() {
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
    if (finished) jobs_.pop_front();  // an unanswered Reply answers -32603 as it goes
  }
  schedule();
}

void SimEntry::publish_time() { t_.store(sim_ ? sim_->t() : t_.load()); }

bool SimEntry::alive(const Reply& reply) {
  if (!destroyed_) return true;
  reply.error(unknown_simulation(id_));
  return false;
}

std::optional<RpcError> SimEntry::over_sample_limit(double t_end_s) const {
  const double samples = (std::floor(t_end_s / sim_->sample_dt()) + 1) * static_cast<double>(robot_ids_.size());
  if (samples <= static_cast<double>(core_.config.limits.max_samples)) return std::nullopt;
  return protocol::limit_exceeded("max_samples", "reaching t = " + format_number(t_end_s) + " s would record " +
                                                     format_number(samples) +
                                                     " robot-samples; the limit per simulation is " +
                                                     std::to_string(core_.config.limits.max_samples));
}

// Several samples per Simulation::advance_to call, when they fit: each call ends in a pass over
// every robot and a barrier (inside it, each robot integrates chunks of up to 32 samples), so one
// sample per call cost 31 % at 1,000 robots in-process (BM_ManyRobotsPerSample), and through the
// server (1,000 robots, sim.step 5 s, 2 workers) gave 3,000 to 7,600 robot-s/s where pieces give
// 6,500 to 8,400. Results do not depend on where a run is cut, so piece sizes change no number.
constexpr int kMaxPieceSamples = 32;

int SimEntry::piece_samples() const {
  if (!subscriptions_.empty() || !(sample_wall_s_ > 0)) return 1;
  const double budget_s = 0.25 * std::chrono::duration<double>(core_.config.work_slice).count();
  const double fit = std::floor(budget_s / sample_wall_s_);
  return fit >= kMaxPieceSamples ? kMaxPieceSamples : std::max(1, static_cast<int>(fit));
}

double SimEntry::piece_end(int samples) const {
  double end = sim_->t();
  for (int k = 0; k < samples; ++k) end = sim_->next_sample_time(end);
  return end;
}

bool SimEntry::advance_piece(double limit_s, int samples) {
  const double before = sim_->t();
  const auto start = Clock::now();
  sim_->advance_to(std::min(piece_end(samples), limit_s));
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  // A piece cut short by limit_s counts as a whole one: an estimate on the high side only makes
  // the next piece smaller.
  sample_wall_s_ = wall_s / samples;
  publish_time();
  emit_subscriptions();
  return sim_->t() > before;
}

SimEntry::Progress SimEntry::advance_slice(double t_end_s, std::optional<RpcError>& error) {
  const auto deadline = Clock::now() + core_.config.work_slice;
  try {
    while (sim_->t() < t_end_s) {
      if (core_.stopping.load()) {
        error.emplace(ErrorCode::internal_error, "server shutting down", nlohmann::json{{"t", sim_->t()}});
        return Progress::failed;
      }
      if (!advance_piece(t_end_s, piece_samples())) break;  // within round-off of the end
      if (Clock::now() >= deadline && sim_->t() < t_end_s) return Progress::more;
    }
    return Progress::done;
  } catch (const sim::SolverError& e) {
    publish_time();
    error.emplace(solver_failure(e, sim_->t()));
  } catch (const sim::InputError& e) {
    error.emplace(from_input_error(e, "dt"));
  } catch (const std::exception& e) {
    error.emplace(ErrorCode::internal_error, e.what());
  }
  publish_time();
  return Progress::failed;
}

void SimEntry::emit_subscriptions() {
  if (subscriptions_.empty()) return;
  const double t = sim_->t();
  std::optional<std::vector<sim::RobotState>> states;
  for (auto it = subscriptions_.begin(); it != subscriptions_.end();) {
    auto session = it->session.lock();
    if (!session || !session->is_open()) {
      it = subscriptions_.erase(it);
      continue;
    }
    if (t + slack(it->every_s) >= it->next_k * it->every_s) {
      if (!states) states = sim_->states();
      std::string line = protocol::serialize_notification_text(
          "sim.state", protocol::state_notification_text(id_, it->id, t, *states));
      session->send_state(it->id, std::move(line), kStateInsertAt);
      it->next_k = first_multiple_after(t, it->every_s);
    }
    ++it;
  }
}

void SimEntry::finish_run(protocol::FinishReason reason, const RpcError* error) {
  if (!run_.active) return;
  run_.active = false;
  run_.waiting = false;
  pace_timer_.cancel();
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

void SimEntry::run_slice() {
  const auto deadline = Clock::now() + core_.config.work_slice;
  while (true) {
    if (core_.stopping.load()) return finish_run(protocol::FinishReason::paused);
    const double t = sim_->t();
    if (t >= run_.until_s) return finish_run(protocol::FinishReason::done);
    if (run_.rate > 0) {
      // Pacing: the next piece is taken once the wall clock has passed its middle, so sim time
      // stays within half a sample of rate x wall time, ahead or behind.
      const double next = std::min(sim_->next_sample_time(t), run_.until_s);
      const double middle_s = 0.5 * (t + next);
      const auto now = Clock::now();
      const double allowed_s =
          run_.t_start_s + run_.rate * std::chrono::duration<double>(now - run_.wall_start).count();
      if (middle_s > allowed_s) {
        // Wake when the middle is due, but at least every second: a tiny rate would otherwise
        // ask for a wait beyond the clock's range. Waking early only re-checks.
        const double wait_s = std::min(1.0, std::max(0.001, (middle_s - allowed_s) / run_.rate));
        const auto wake = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait_s));
        run_.waiting = true;
        pace_timer_.expires_at(wake);
        pace_timer_.async_wait([self = shared_from_this(), generation = run_.generation](const boost::system::error_code&) {
          if (!self->run_.active || self->run_.generation != generation) return;
          self->run_.waiting = false;
          self->schedule();
        });
        return;
      }
    }
    // Paced runs take one sample at a time (the pacing above is per sample); so does a run
    // whose next piece would pass the sample limit, which then stops at the last sample allowed.
    int samples = run_.rate > 0 ? 1 : piece_samples();
    if (samples > 1 && over_sample_limit(std::min(piece_end(samples), run_.until_s))) samples = 1;
    if (auto over = over_sample_limit(sim_->next_sample_time(t))) {  // an open-ended run
      return finish_run(protocol::FinishReason::error, &*over);
    }
    try {
      if (!advance_piece(run_.until_s, samples)) return finish_run(protocol::FinishReason::done);
    } catch (const sim::SolverError& e) {
      publish_time();
      const RpcError error = solver_failure(e, sim_->t());
      return finish_run(protocol::FinishReason::error, &error);
    } catch (const std::exception& e) {
      publish_time();
      const RpcError error(ErrorCode::internal_error, e.what());
      return finish_run(protocol::FinishReason::error, &error);
    }
    if (Clock::now() >= deadline) return;  // the next turn goes on; queued requests come first
  }
}

void SimEntry::step(protocol::SimStepParams params, Reply reply) {
  auto t_end = std::make_shared<std::optional<double>>();
  enqueue([this, params = std::move(params), reply = std::move(reply), t_end]() -> bool {
    if (!t_end->has_value()) {
      if (!alive(reply)) return true;
      if (run_.active) {
        reply.error(RpcError(ErrorCode::busy, "simulation " + id_ + " is running (sim.pause it first)", "sim"));
        return true;
      }
      const double end = sim_->t() + params.dt_s;
      if (!std::isfinite(end) || !(end > sim_->t())) {
        reply.error(protocol::invalid_params("dt", "too small to advance the simulation time"));
        return true;
      }
      if (auto over = over_sample_limit(end)) {
        reply.error(*over);
        return true;
      }
      *t_end = end;
    }
    std::optional<RpcError> error;
    switch (advance_slice(**t_end, error)) {
      case Progress::more: return false;
      case Progress::done: reply.result_text(protocol::states_result_text(sim_->t(), sim_->states())); return true;
      case Progress::failed: reply.error(*error); return true;
    }
    return true;
  });
}

void SimEntry::advance_then(double t_end_s, std::function<void(sim::Simulation&, const RpcError*)> done) {
  enqueue([this, t_end_s, done = std::move(done), checked = false]() mutable -> bool {
    std::optional<RpcError> error;
    if (!checked) {
      checked = true;
      if (auto over = over_sample_limit(t_end_s)) {
        done(*sim_, &*over);
        return true;
      }
    }
    const Progress progress = advance_slice(t_end_s, error);
    if (progress == Progress::more) return false;
    done(*sim_, error ? &*error : nullptr);
    return true;
  });
}

void SimEntry::run(protocol::SimRunParams params, Reply reply) {
  enqueue([this, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    if (run_.active) {
      reply.error(RpcError(ErrorCode::busy, "simulation " + id_ + " is already running", "sim"));
      return true;
    }
    const double t = sim_->t();
    double until = std::numeric_limits<double>::infinity();
    if (params.duration_s) {
      until = t + *params.duration_s;
      if (!std::isfinite(until) || !(until > t)) {
        reply.error(protocol::invalid_params("duration", "too small or too large to run for"));
        return true;
      }
    } else if (params.until_s) {
      until = *params.until_s;
      if (!(until > t)) {
        reply.error(protocol::invalid_params("until", "must be after the simulation time " + format_number(t) + " s"));
        return true;
      }
    }
    if (std::isfinite(until)) {
      if (auto over = over_sample_limit(until)) {
        reply.error(*over);
        return true;
      }
    }
    run_.active = true;
    ++run_.generation;
    run_.starter = reply.weak_session();
    run_.rate = params.rate;
    run_.until_s = until;
    run_.t_start_s = t;
    run_.wall_start = Clock::now();
    run_.waiting = false;
    running_.store(true);
    reply.result(protocol::running_result(t, true));
    return true;  // turn() schedules the run's first slice
  });
}

void SimEntry::pause(Reply reply) {
  enqueue([this, reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    finish_run(protocol::FinishReason::paused);
    reply.result(protocol::running_result(sim_->t(), false));
    return true;
  });
}

void SimEntry::stop_run() {
  enqueue([this]() -> bool {
    if (!destroyed_) finish_run(protocol::FinishReason::paused);
    return true;
  });
}

void SimEntry::command(protocol::SimCommandParams params, Reply reply) {
  enqueue([this, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    if (!sim_->has_robot(params.robot)) {
      reply.error(unknown_robot(params.robot));
      return true;
    }
    const sim::Drive drive = sim_->drive(params.robot);
    if (drive != params.input) {
      const std::string given = sim::to_string(params.input);
      reply.error(protocol::invalid_params(given, "robot '" + params.robot + "' is in " + sim::to_string(drive) +
                                                      " drive: send " + sim::to_string(drive)));
      return true;
    }
    // While running the simulation sits at a sample boundary between slices: "now" is that
    // boundary, the first one the integration has not passed.
    const double at = params.at_s.value_or(sim_->t());
    try {
      sim_->command(params.robot, at, params.value);
    } catch (const sim::InputError& e) {
      reply.error(from_input_error(e, "at"));
      return true;
    } catch (const sim::UnknownRobot&) {
      reply.error(unknown_robot(params.robot));
      return true;
    }
    reply.result(protocol::time_result(std::max(at, sim_->t())));
    return true;
  });
}

void SimEntry::state(protocol::SimStateParams params, Reply reply) {
  enqueue([this, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    if (!reply.session().is_open()) {  // a query nobody will read
      reply.abandon();
      return true;
    }
    if (params.robot) {
      if (!sim_->has_robot(*params.robot)) {
        reply.error(unknown_robot(*params.robot));
        return true;
      }
      reply.result_text(protocol::states_result_text(sim_->t(), {sim_->state(*params.robot)}));
    } else {
      reply.result_text(protocol::states_result_text(sim_->t(), sim_->states()));
    }
    return true;
  });
}

void SimEntry::trajectory(protocol::SimTrajectoryParams params, Reply reply) {
  enqueue([this, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    if (!reply.session().is_open()) {  // a query nobody will read
      reply.abandon();
      return true;
    }
    if (params.robot) {
      if (!sim_->has_robot(*params.robot)) {
        reply.error(unknown_robot(*params.robot));
        return true;
      }
      reply.result(protocol::trajectories_result({sim_->trajectory(*params.robot, params.since_s, params.stride)}));
    } else {
      reply.result(protocol::trajectories_result(sim_->trajectories(params.since_s, params.stride)));
    }
    return true;
  });
}

void SimEntry::render(protocol::SimRenderParams params, Reply reply) {
  enqueue([this, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    if (!reply.session().is_open()) {  // nobody to show it to
      reply.abandon();
      return true;
    }
    // The samples are taken here, in order with the other requests; drawing takes long enough
    // to be done off the strand, so the simulation can go on meanwhile.
    PictureRequest picture{params.size, params.robots, params.window_m, name_};
    asio::post(core_.workers, [&core = core_, picture = std::move(picture), tracks = Pictures::tracks(*sim_),
                               reply]() {
      try {
        reply.result(protocol::png_result(picture.size.width_px, picture.size.height_px,
                                          core.pictures.png(picture, tracks)));
      } catch (const RpcError& e) {
        reply.error(e);
      } catch (const std::exception& e) {
        reply.error(RpcError(ErrorCode::internal_error, e.what()));
      }
    });
    return true;
  });
}

void SimEntry::subscribe(double every_s, Reply reply) {
  enqueue([this, every_s, reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    const std::string id = "sub-" + std::to_string(core_.next_subscription.fetch_add(1));
    Session& session = reply.session();
    if (!session.add_subscription(id, weak_from_this())) {
      if (!session.is_open()) {
        reply.abandon();
      } else {
        reply.error(protocol::limit_exceeded("max_subscriptions", "a connection may hold " +
                                                                      std::to_string(core_.config.max_subscriptions) +
                                                                      " subscriptions"));
      }
      return true;
    }
    subscriptions_.push_back(Subscription{id, reply.weak_session(), every_s, first_multiple_after(sim_->t(), every_s)});
    reply.result(protocol::subscription_result(id));
    return true;
  });
}

void SimEntry::unsubscribe(std::string subscription) {
  enqueue([this, subscription = std::move(subscription)]() -> bool {
    std::erase_if(subscriptions_, [&](const Subscription& s) { return s.id == subscription; });
    return true;
  });
}

void SimEntry::destroy(Reply reply) {
  enqueue([this, reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    finish_run(protocol::FinishReason::destroyed);
    destroyed_ = true;
    for (const auto& s : subscriptions_) {
      if (auto session = s.session.lock()) session->forget_subscription(s.id);
    }
    subscriptions_.clear();
    core_.registry.remove(id_);
    publish_time();
    sim_.reset();  // the memory goes now, not when the last queued request has been refused
    reply.result(protocol::empty_result());
    return true;
  });
}

void SimEntry::inspect(std::function<void(sim::Simulation&)> fn, Reply reply) {
  enqueue([this, fn = std::move(fn), reply = std::move(reply)]() -> bool {
    if (!alive(reply)) return true;
    fn(*sim_);
    return true;
  });
}

}  // namespace twomr::server
