// Whatever arrives on a connection, the server answers (or ignores) it and keeps serving:
// seeded random garbage, broken requests and valid ones with random params, on several
// connections at once, then a clean request on each.
#include "server_test_util.hpp"

#include <random>

namespace twomr::server::testing {
namespace {

class Robustness : public ServerFixture {};

std::string random_line(std::mt19937& rng, const std::string& sim) {
  static const std::vector<std::string> methods = {
      "server.info", "model.presets", "model.describe", "sim.create", "sim.list", "sim.destroy", "sim.command",
      "sim.step", "sim.run", "sim.pause", "sim.state", "sim.trajectory", "sim.render", "sim.subscribe",
      "sim.unsubscribe", "scenario.run", "auth", "rpc.nothing"};
  static const std::vector<std::string> keys = {"sim", "dt", "robot", "torque", "voltage", "at", "duration", "until",
                                                "rate", "every", "subscription", "robots", "sample_dt", "since",
                                                "stride", "width", "height", "window", "scenario", "render", "keep"};
  const std::vector<json> values = {0, -1, 0.01, 1e308, "", sim, "r", nullptr, true, json::array(), json::object(),
                                    {0, 0, 0}, {1, 2}, {0, 0, 1, 1}, 16, 5000, {{{"id", "r"}, {"model", "newton-euler"}}}};
  auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const std::size_t kind = pick(10);
  if (kind < 6) {
    json params = json::object();
    for (std::size_t k = pick(5); k > 0; --k) params[keys[pick(keys.size())]] = values[pick(values.size())];
    json request{{"jsonrpc", "2.0"}, {"method", methods[pick(methods.size())]}, {"params", params}};
    if (pick(4)) request["id"] = "random-" + std::to_string(pick(1000));  // never the id call() waits for
    std::string text = request.dump();
    if (kind == 5) {  // cut or spliced
      const std::size_t at = pick(text.size());
      const std::vector<std::string> splices = {"1e400", "NaN", "\\u0000", "\"", "{", "]", "-", std::string(330, '9')};
      text = text.substr(0, at) + splices[pick(splices.size())] + text.substr(at);
    }
    return text;
  }
  if (kind < 8) {
    std::string bytes(pick(200) + 1, ' ');
    for (char& c : bytes) {
      c = static_cast<char>(pick(256));
      if (c == '\n') c = ' ';
    }
    return bytes;
  }
  if (kind == 8) return std::string(pick(100) + 1, '[');
  return "[" + std::string(pick(3), ' ') + "]";
}

TEST_F(Robustness, RandomInputOnManyConnectionsNeverStopsTheServer) {
  auto owner = connect();
  const std::string sim = sim_of(owner->result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  std::vector<std::thread> threads;
  std::vector<std::string> failures(4);
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&, i] {
      try {
        std::mt19937 rng(1234 + i);
        TestClient c(port);
        for (int k = 0; k < 1500; ++k) {
          c.send_line(random_line(rng, sim));
          while (c.read_line(0ms)) {
          }
        }
        // Still answering, in order with everything before it.
        const json info = c.call("server.info", nullptr, 60s);
        if (!info.contains("result")) failures[i] = info.dump();
      } catch (const std::exception& e) {
        failures[i] = e.what();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& f : failures) EXPECT_TRUE(f.empty()) << f;
  auto fresh = connect();
  EXPECT_EQ(fresh->result("server.info").at("protocol"), 1);
}

}  // namespace
}  // namespace twomr::server::testing
