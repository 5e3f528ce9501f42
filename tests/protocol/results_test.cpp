#include "twomr/protocol/results.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/scenario/simulation.hpp"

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

  const auto scenario = scenario_result(std::nullopt, "line", simulation.t(), simulation.states(), nullptr, nullptr);
  EXPECT_EQ(scenario.at("name"), "line");
  EXPECT_FALSE(scenario.contains("sim"));
  EXPECT_FALSE(scenario.contains("trajectories"));
  EXPECT_FALSE(scenario.contains("png"));
  const auto kept_trajectories = simulation.trajectories();
  const std::string png = "PNG";
  const auto full =
      scenario_result(std::string("s9"), "line", simulation.t(), simulation.states(), &kept_trajectories, &png);
  EXPECT_EQ(full.at("sim"), "s9");
  EXPECT_EQ(full.at("trajectories").size(), 1u);
  EXPECT_EQ(full.at("png"), "UE5H");
}

// Doubles that stress nlohmann's formatting: signed zeros, denormals, the extremes, integers
// (dumped with ".0"), values that need 17 digits, non-finite ones (null), and any bit pattern.
double tricky_double(std::mt19937_64& rng) {
  static const double kSpecial[] = {0.0,
                                    -0.0,
                                    1.0,
                                    3.0,
                                    -2.0,
                                    1e16,
                                    1e17,
                                    123456789012345678.0,
                                    0.1,
                                    1.0 / 3.0,
                                    -2.5e-7,
                                    1e-300,
                                    1e300,
                                    -1e300,
                                    5e-324,
                                    -5e-324,
                                    std::numeric_limits<double>::denorm_min(),
                                    std::numeric_limits<double>::min(),
                                    std::numeric_limits<double>::min() / 3,
                                    std::numeric_limits<double>::max(),
                                    std::numeric_limits<double>::lowest(),
                                    std::numeric_limits<double>::epsilon(),
                                    std::numeric_limits<double>::quiet_NaN(),
                                    -std::numeric_limits<double>::quiet_NaN(),
                                    std::numeric_limits<double>::signaling_NaN(),
                                    std::numeric_limits<double>::infinity(),
                                    -std::numeric_limits<double>::infinity()};
  switch (rng() % 5) {
    case 0: return kSpecial[rng() % std::size(kSpecial)];
    case 1: return std::bit_cast<double>(rng());  // any exponent, NaN payloads, denormals
    case 2: return static_cast<double>(static_cast<std::int64_t>(rng() % 2000001) - 1000000);
    case 3: return std::uniform_real_distribution<double>(-10.0, 10.0)(rng);
    default: {
      const double mantissa = std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
      return std::ldexp(mantissa, static_cast<int>(rng() % 2100) - 1075);
    }
  }
}

// Robot ids with everything the serializer escapes or replaces: quotes, backslashes, control
// characters, DEL, valid multi-byte UTF-8, and invalid UTF-8 (lone continuation bytes, truncated
// sequences, surrogates, overlong forms, beyond U+10FFFF), plus random bytes.
std::string tricky_id(std::mt19937_64& rng) {
  static const std::string kSpecial[] = {"r1",
                                         "",
                                         "q\"uote",
                                         "back\\slash",
                                         "\\\"",
                                         "tab\tnew\nline\rcr\bbs\fff",
                                         std::string("nul\0byte", 8),
                                         "\x01\x1f\x7f",
                                         "/slash",
                                         "caf\xc3\xa9 \xe6\xbc\xa2 \xf0\x9f\x98\x80",
                                         "bad \xff byte",
                                         "\x80",
                                         "trunc \xc3",
                                         "\xe6\xbc",
                                         "surrogate \xed\xa0\x80",
                                         "overlong \xc0\xaf",
                                         "too big \xf4\x90\x80\x80",
                                         "\xfe\xfe\xff\xff"};
  if (rng() % 3 != 0) return kSpecial[rng() % std::size(kSpecial)];
  // Now and then longer than the writer's stack buffer.
  std::string id(rng() % 8 == 0 ? rng() % 1200 : rng() % 12, '\0');
  for (char& c : id) c = static_cast<char>(rng() % 2 ? rng() % 256 : 0x20 + rng() % 0x5f);
  return id;
}

std::vector<sim::RobotState> tricky_states(std::mt19937_64& rng, std::size_t robots) {
  std::vector<sim::RobotState> states(robots);
  for (auto& s : states) {
    s.id = tricky_id(rng);
    s.t_s = tricky_double(rng);
    for (auto* triple : {&s.obs.pose, &s.obs.velocity, &s.obs.wheel_speed_rad_s, &s.obs.current_A, &s.obs.slip_m_s}) {
      for (double& v : *triple) v = tricky_double(rng);
    }
    s.obs.energy = {tricky_double(rng), tricky_double(rng), tricky_double(rng)};
    s.obs.supplied_power_W = tricky_double(rng);  // not part of a state's JSON
    s.obs.dissipated_power_W = tricky_double(rng);
  }
  return states;
}

// Every kind of id JSON-RPC allows (numbers of each nlohmann type, strings, null), including
// strings the serializer must escape or repair.
std::vector<json> request_ids() {
  return {json(0),
          json(1),
          json(-1),
          json(42u),
          json(std::numeric_limits<std::int64_t>::min()),
          json(std::numeric_limits<std::int64_t>::max()),
          json(std::numeric_limits<std::uint64_t>::max()),
          json(2.5),
          json(-0.0),
          json(1e300),
          json(3.0),
          json("abc"),
          json(""),
          json("q\"\\\x01\t caf\xc3\xa9"),
          json("bad \xff"),
          json(nullptr)};
}

TEST(StatesText, IsTheDumpOfTheJsonResultByteForByte) {
  std::mt19937_64 rng(20240611);
  const auto ids = request_ids();
  for (int round = 0; round < 3000; ++round) {
    const std::size_t robots = round % 7 == 0 ? 0 : round % 50 == 1 ? 40 + rng() % 20 : 1 + rng() % 5;
    const auto states = tricky_states(rng, robots);
    const double t = tricky_double(rng);
    const json& id = ids[rng() % ids.size()];
    const std::string expected = serialize_result(id, states_result(t, states));
    ASSERT_EQ(serialize_result_text(id, states_result_text(t, states)), expected) << "round " << round;
    ASSERT_EQ(states_result_text(t, states), dump(states_result(t, states))) << "round " << round;
  }
}

TEST(StatesText, NotificationIsTheDumpOfTheJsonNotificationByteForByte) {
  std::mt19937_64 rng(7);
  for (int round = 0; round < 1000; ++round) {
    const std::size_t robots = round % 5 == 0 ? 0 : 1 + rng() % 4;
    const auto states = tricky_states(rng, robots);
    const double t = tricky_double(rng);
    // Appended, not "s" + to_string: GCC 12 warns falsely (-Wrestrict) on operator+(const char*, string&&).
    const std::string sim = round % 2 ? std::string("s").append(std::to_string(round)) : tricky_id(rng);
    const std::string subscription = round % 3 ? std::string("sub").append(std::to_string(round)) : tricky_id(rng);
    const std::string expected = serialize_notification("sim.state", state_notification(sim, subscription, t, states));
    ASSERT_EQ(serialize_notification_text("sim.state", state_notification_text(sim, subscription, t, states)),
              expected)
        << "round " << round;
  }
}

TEST(StatesText, RealSimulationStatesKeepTheirBytes) {
  sim::SimulationConfig config;
  config.sample_dt_s = 0.01;
  for (const char* id : {"r1", "caf\xc3\xa9 \"2\""}) {
    sim::RobotSpec spec;
    spec.id = id;
    spec.model = sim::ModelKind::newton_euler;
    spec.commands.push_back({0.0, {0.0, 1.0, 1.0}});
    config.robots.push_back(spec);
  }
  sim::Simulation simulation(config);
  for (int k = 0; k < 5; ++k) {
    const std::string text = states_result_text(simulation.t(), simulation.states());
    EXPECT_EQ(text, dump(states_result(simulation.t(), simulation.states())));
    EXPECT_EQ(serialize_result_text(k, text), serialize_result(k, states_result(simulation.t(), simulation.states())));
    simulation.step(0.1);
  }
  // The order nlohmann's sorted objects dump in, spelled out once for the reader.
  const std::string text = states_result_text(simulation.t(), {simulation.states().at(0)});
  EXPECT_EQ(text.rfind(R"({"robots":[{"control":"open-loop","current":[)", 0), 0u) << text;
  std::size_t at = 0;
  for (const char* key : {"\"control\":", "\"current\":", "\"energy\":{\"dissipated\":", "\"stored\":", "\"supplied\":",
                          "\"id\":\"r1\"", "\"odometry\":", "\"pose\":", "\"saturated\":false", "\"slip\":", "\"t\":",
                          "\"target\":", "\"velocity\":", "\"wheel_speed\":", "],\"t\":"}) {
    const std::size_t next = text.find(key, at);
    ASSERT_NE(next, std::string::npos) << key << " after " << at << " in " << text;
    at = next;
  }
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
