#include "sim_methods.hpp"

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <boost/asio/post.hpp>

#include "core.hpp"
#include "pictures.hpp"
#include "session.hpp"
#include "sim_actor.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/server/rpc_errors.hpp"
#include "twomr/core/format.hpp"

namespace twomr::server::sim_methods {

namespace asio = boost::asio;
using protocol::ErrorCode;
using protocol::RpcError;
using sim::format_number;

namespace {

// -32002 with the robots the simulation has (and the nearest id), so the message says what to send.
RpcError unknown_robot_in(const sim::Simulation& sim, const std::string& id) {
  return RpcError(ErrorCode::unknown_robot, sim::UnknownRobot(id, sim.robot_ids()).what(), "robot");
}

// The log reaches the state directory before the answer (docs/protocol.md "Durability"); false,
// answered with -32603, if it could not be written.
bool log_synced(SimActor& actor, const Reply& reply) {
  try {
    actor.sync_log();
    return true;
  } catch (const std::exception& e) {
    reply.error(RpcError(ErrorCode::internal_error, std::string("the change is made but not saved: ") + e.what()));
    return false;
  }
}

// A read-only request: answered on the strand in order with the others, dropped unread when its
// connection has closed; answer(sim) gives the reply.
template <class Answer>
void enqueue_query(SimActor& actor, Reply reply, Answer answer) {
  actor.enqueue([&actor, reply = std::move(reply), answer = std::move(answer)]() mutable -> bool {
    if (!actor.alive(reply)) return true;
    if (!reply.session().is_open()) {  // a query nobody will read
      reply.abandon();
      return true;
    }
    answer(std::as_const(actor.simulation()), reply);
    return true;
  });
}

}  // namespace

void step(SimActor& actor, protocol::SimStepParams params, Reply reply) {
  auto t_end = std::make_shared<std::optional<double>>();
  actor.enqueue([&actor, params = std::move(params), reply = std::move(reply), t_end]() -> bool {
    sim::Simulation* sim = nullptr;
    if (!t_end->has_value()) {
      if (!actor.alive(reply)) return true;
      sim = &actor.simulation();
      if (actor.run_active()) {
        reply.error(RpcError(ErrorCode::busy, "simulation " + actor.id() + " is running (sim.pause it first)", "sim"));
        return true;
      }
      const double end = sim->t() + params.dt_s;
      if (!std::isfinite(end) || !(end > sim->t())) {
        reply.error(protocol::invalid_params("dt", "too small to advance the simulation time"));
        return true;
      }
      if (auto over = actor.admit(end)) {
        reply.error(*over);
        return true;
      }
      *t_end = end;
    }
    sim = &actor.simulation();
    if (actor.interrupt_pending()) {  // a sim.pause or sim.destroy came after it: answer where it is
      reply.result(protocol::interrupted_step_result(sim->t(), sim->states()));
      return true;
    }
    actor.set_stepping();
    std::optional<RpcError> error;
    const SimActor::Progress progress = actor.advance_slice(**t_end, error);
    if (progress == SimActor::Progress::more) return false;
    if (!log_synced(actor, reply)) return true;
    switch (progress) {
      case SimActor::Progress::more: return false;
      case SimActor::Progress::done: reply.result_text(protocol::states_result_text(sim->t(), sim->states())); return true;
      case SimActor::Progress::failed: reply.error(*error); return true;
    }
    return true;
  });
}

void run(SimActor& actor, protocol::SimRunParams params, Reply reply) {
  actor.enqueue([&actor, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    if (actor.run_active()) {
      reply.error(RpcError(ErrorCode::busy, "simulation " + actor.id() + " is already running", "sim"));
      return true;
    }
    const double t = actor.simulation().t();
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
      if (auto over = actor.admit(until)) {
        reply.error(*over);
        return true;
      }
    }
    actor.start_run(params.rate, until, reply.weak_session());
    reply.result(protocol::running_result(t, true));
    return true;  // turn() schedules the run's first slice
  });
}

void pause(SimActor& actor, protocol::SimRefParams, Reply reply) {
  actor.enqueue_interrupting([&actor, reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    actor.finish_run(protocol::FinishReason::paused);
    reply.result(protocol::running_result(actor.simulation().t(), false));
    return true;
  });
}

void command(SimActor& actor, protocol::SimCommandParams params, Reply reply) {
  actor.enqueue([&actor, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    sim::Simulation& sim = actor.simulation();
    if (!sim.has_robot(params.robot)) {
      reply.error(unknown_robot_in(sim, params.robot));
      return true;
    }
    const sim::Drive drive = sim.drive(params.robot);
    if (!params.closed_loop && drive != params.input) {
      const std::string given = sim::to_string(params.input);
      reply.error(protocol::invalid_params(given, "robot '" + params.robot + "' is in " + sim::to_string(drive) +
                                                      " drive: send " + sim::to_string(drive)));
      return true;
    }
    // While running the simulation sits at a sample boundary between slices: "now" is that
    // boundary, the first one the integration has not passed.
    const double at = params.at_s.value_or(sim.t());
    if (auto over = actor.admit_command()) {  // its log record must fit in the memory budget
      reply.error(*over);
      return true;
    }
    actor.before_change();
    try {
      if (params.closed_loop) {
        sim.send_command(params.robot, at, *params.closed_loop);
      } else {
        sim.command(params.robot, at, params.value);
      }
    } catch (...) {
      reply.error(current_rpc_error({.input_field = "at", .t_s = std::nullopt}));
      return true;
    }
    if (sim::SimLog* log = actor.log()) {
      if (params.closed_loop) {
        log->command(sim, params.robot, at, *params.closed_loop);
      } else {
        log->command(sim, params.robot, at, params.value);
      }
    }
    if (!log_synced(actor, reply)) return true;
    reply.result(protocol::time_result(std::max(at, sim.t())));
    return true;
  });
}

void state(SimActor& actor, protocol::SimStateParams params, Reply reply) {
  enqueue_query(actor, std::move(reply), [params = std::move(params)](const sim::Simulation& sim, Reply& reply) {
    if (!params.robot) {
      reply.result_text(protocol::with_state_hash(protocol::states_result_text(sim.t(), sim.states()), sim::state_hash(sim)));
    } else if (sim.has_robot(*params.robot)) {
      reply.result_text(protocol::with_state_hash(protocol::states_result_text(sim.t(), {sim.state(*params.robot)}),
                                                  sim::state_hash(sim)));
    } else {
      reply.error(unknown_robot_in(sim, *params.robot));
    }
  });
}

void trajectory(SimActor& actor, protocol::SimTrajectoryParams params, Reply reply) {
  enqueue_query(actor, std::move(reply), [params = std::move(params)](const sim::Simulation& sim, Reply& reply) {
    if (!params.robot) {
      reply.result(protocol::trajectories_result(sim.trajectories(params.since_s, params.stride),
                                                 sim.events(params.since_s), sim.first_sample_time(),
                                                 sim.events_from()));
    } else if (sim.has_robot(*params.robot)) {
      reply.result(protocol::trajectories_result({sim.trajectory(*params.robot, params.since_s, params.stride)},
                                                 sim.events(params.since_s, *params.robot), sim.first_sample_time(),
                                                 sim.events_from()));
    } else {
      reply.error(unknown_robot_in(sim, *params.robot));
    }
  });
}

void render(SimActor& actor, protocol::SimRenderParams params, Reply reply) {
  actor.enqueue([&actor, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    if (!reply.session().is_open()) {  // nobody to show it to
      reply.abandon();
      return true;
    }
    // The samples are taken here, in order with the other requests; drawing takes long enough
    // to be done off the strand, so the simulation can go on meanwhile.
    ServerCore& core = actor.core();
    PictureRequest picture{params.size, params.robots, params.window_m, params.title.value_or(actor.name())};
    asio::post(core.workers, [&core, picture = std::move(picture), scene = Pictures::scene(actor.simulation()),
                              reply]() {
      try {
        const Picture drawn = core.pictures.draw(picture, scene);
        reply.result(protocol::png_result(drawn.width_px, drawn.height_px, drawn.png));
      } catch (...) {
        reply.error(current_rpc_error());
      }
    });
    return true;
  });
}

void subscribe(SimActor& actor, protocol::SimSubscribeParams params, Reply reply) {
  actor.enqueue([&actor, every_s = params.every_s, reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    ServerCore& core = actor.core();
    const std::string id = "sub-" + std::to_string(core.next_subscription.fetch_add(1));
    Session& session = reply.session();
    if (!session.add_subscription(id, actor.weak_from_this())) {
      if (!session.is_open()) {
        reply.abandon();
      } else {
        reply.error(protocol::limit_exceeded("max_subscriptions", "a connection may hold " +
                                                                      std::to_string(core.config.max_subscriptions) +
                                                                      " subscriptions"));
      }
      return true;
    }
    actor.subscriptions().add(id, reply.weak_session(), every_s, actor.simulation().t());
    reply.result(protocol::subscription_result(id));
    return true;
  });
}

void unsubscribe(SimActor& actor, std::string subscription) {
  actor.enqueue([&actor, subscription = std::move(subscription)]() -> bool {
    actor.subscriptions().remove(subscription);
    return true;
  });
}

void destroy(SimActor& actor, protocol::SimRefParams, Reply reply) {
  actor.enqueue_interrupting([&actor, reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    actor.destroy();
    reply.result(protocol::empty_result());
    return true;
  });
}

}  // namespace twomr::server::sim_methods
