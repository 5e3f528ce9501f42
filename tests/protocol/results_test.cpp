#include "twomr/protocol/results.hpp"

#include <gtest/gtest.h>

#include "twomr/sim/simulation.hpp"

namespace twomr::protocol {
namespace {

TEST(Base64, Rfc4648Vectors) {
  EXPECT_EQ(base64_encode(""), "");
  EXPECT_EQ(base64_encode("f"), "Zg==");
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  EXPECT_EQ(base64_encode("foo"), "Zm9v");
  EXPECT_EQ(base64_encode("foob"), "Zm9vYg==");
  EXPECT_EQ(base64_encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64_encode(std::string("\x89PNG\r\n\x1a\n", 8)), "iVBORw0KGgo=");
}

TEST(ServerInfo, HasEveryFieldOfTheContract) {
  ServerInfo info;
  info.version = "0.1.0";
  info.threads = 4;
  info.limits.max_message_bytes = 8u << 20;
  const auto j = server_info_result(info);
  for (const char* key : {"name", "version", "protocol", "uptime_s", "simulations", "robots", "threads", "limits"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j.at("protocol"), 1);
  EXPECT_EQ(j.at("limits").at("max_message_bytes"), 8u << 20);
  for (const char* key : {"max_simulations", "max_robots", "max_step_s", "max_image_px", "max_connections"}) {
    EXPECT_TRUE(j.at("limits").contains(key)) << key;
  }
}

TEST(Presets, PaperHasTheParametersOfModelMd) {
  const auto j = presets_result();
  const auto& paper = j.at("presets").at("paper");
  EXPECT_EQ(paper.at("m"), 9.5);
  EXPECT_EQ(paper.at("Iz"), 0.17);
  EXPECT_EQ(paper.size(), sim::RobotParams::names().size());
}

TEST(States, ResultShapesFromARealSimulation) {
  sim::SimulationConfig config;
  config.sample_dt_s = 0.01;
  sim::RobotSpec spec;
  spec.id = "r1";
  spec.model = sim::ModelKind::newton_euler;
  spec.commands.push_back({0.0, {0.0, 1.0, 1.0}});
  config.robots.push_back(spec);
  sim::Simulation simulation(config);
  simulation.step(0.1);

  const auto states = states_result(simulation.t(), simulation.states());
  EXPECT_DOUBLE_EQ(states.at("t").get<double>(), 0.1);
  ASSERT_EQ(states.at("robots").size(), 1u);
  const auto& r = states.at("robots")[0];
  EXPECT_EQ(r.at("id"), "r1");
  for (const char* key : {"t", "pose", "velocity", "wheel_speed", "current", "slip", "energy"}) {
    EXPECT_TRUE(r.contains(key)) << key;
  }
  EXPECT_EQ(r.at("pose").size(), 3u);
  EXPECT_GT(r.at("energy").at("supplied").get<double>(), 0.0);  // the motors did work

  const auto trajectories = trajectories_result(simulation.trajectories());
  const auto& tr = trajectories.at("robots").at(0);
  EXPECT_EQ(tr.at("t").size(), 11u);  // 0, 0.01, ..., 0.1
  EXPECT_EQ(tr.at("wheel_speed").size(), 3u);
  EXPECT_EQ(tr.at("x").size(), tr.at("t").size());

  const auto note = state_notification("s1", "sub1", simulation.t(), simulation.states());
  EXPECT_EQ(note.at("subscription"), "sub1");
  EXPECT_EQ(note.at("robots").size(), 1u);

  const auto scenario = scenario_result(std::nullopt, simulation.t(), simulation.states(), nullptr, nullptr);
  EXPECT_FALSE(scenario.contains("sim"));
  EXPECT_FALSE(scenario.contains("trajectories"));
  EXPECT_FALSE(scenario.contains("png"));
  const auto kept_trajectories = simulation.trajectories();
  const std::string png = "PNG";
  const auto full = scenario_result(std::string("s9"), simulation.t(), simulation.states(), &kept_trajectories, &png);
  EXPECT_EQ(full.at("sim"), "s9");
  EXPECT_EQ(full.at("trajectories").size(), 1u);
  EXPECT_EQ(full.at("png"), "UE5H");
}

TEST(Finished, ReasonsAndError) {
  EXPECT_EQ(finished_notification("s", 1.0, FinishReason::done).at("reason"), "done");
  EXPECT_EQ(finished_notification("s", 1.0, FinishReason::paused).at("reason"), "paused");
  EXPECT_EQ(finished_notification("s", 1.0, FinishReason::destroyed).at("reason"), "destroyed");
  const RpcError err(ErrorCode::solver_failure, "CVODE gave up");
  const auto j = finished_notification("s", 0.5, FinishReason::error, &err);
  EXPECT_EQ(j.at("reason"), "error");
  EXPECT_EQ(j.at("error").at("code"), -32003);
}

}  // namespace
}  // namespace twomr::protocol
