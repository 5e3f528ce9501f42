// sim.render and scenario.run's picture: real PNGs of the real trajectories.
#include "server_test_util.hpp"

#include <cstdint>

#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"

namespace twomr::server::testing {
namespace {

class Render : public ServerFixture {};

std::vector<std::uint8_t> base64_decode(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<std::uint8_t> out;
  unsigned buffer = 0;
  int bits = 0;
  for (char c : text) {
    const int v = value(c);
    if (v < 0) continue;  // '=' padding
    buffer = (buffer << 6) | static_cast<unsigned>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((buffer >> bits) & 0xff));
    }
  }
  return out;
}

// Pixels of the robot's colour: its path was drawn.
std::size_t pixels_of(const render::Image& image, render::Rgb colour) {
  std::size_t n = 0;
  for (int y = 0; y < image.height_px; ++y) {
    for (int x = 0; x < image.width_px; ++x) {
      const std::uint8_t* p = image.at(x, y);
      if (p[0] == colour.r && p[1] == colour.g && p[2] == colour.b) ++n;
    }
  }
  return n;
}

TEST_F(Render, SimRenderDrawsTheTrajectory) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"name", "circle"}, {"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  c->result("sim.step", {{"sim", sim}, {"dt", 2.0}});
  const json picture = c->result("sim.render", {{"sim", sim}, {"width", 320}, {"height", 240}});
  EXPECT_EQ(picture.at("format"), "png");
  EXPECT_EQ(picture.at("width"), 320);
  EXPECT_EQ(picture.at("height"), 240);
  const auto bytes = base64_decode(picture.at("png"));
  const render::Image image = render::decode_png(bytes);
  EXPECT_EQ(image.width_px, 320);
  EXPECT_EQ(image.height_px, 240);
  EXPECT_GT(pixels_of(image, render::robot_colour(0)), 50u);

  // Defaults: 800 x 800.
  const json standard = c->result("sim.render", {{"sim", sim}});
  EXPECT_EQ(standard.at("width"), 800);
  EXPECT_EQ(render::decode_png(base64_decode(standard.at("png"))).height_px, 800);
  // A window far from the path shows none of it.
  const json empty = c->result("sim.render", {{"sim", sim}, {"width", 64}, {"height", 64}, {"window", {50, 50, 51, 51}}});
  EXPECT_EQ(pixels_of(render::decode_png(base64_decode(empty.at("png"))), render::robot_colour(0)), 0u);
}

TEST_F(Render, Errors) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  EXPECT_EQ(c->error("sim.render", {{"sim", sim}, {"width", 15}}).at("data"), "width");
  const json big = c->error("sim.render", {{"sim", sim}, {"height", 4097}});
  EXPECT_EQ(big.at("code"), -32006);
  EXPECT_EQ(big.at("data"), "max_image_px");
  const json ghost = c->error("sim.render", {{"sim", sim}, {"robots", {"r", "ghost"}}});
  EXPECT_EQ(ghost.at("code"), -32002);
  EXPECT_EQ(ghost.at("data"), "robots[1]");
  EXPECT_EQ(c->error("sim.render", {{"sim", sim}, {"window", {1, 1, 0, 2}}}).at("data"), "window[2]");
  EXPECT_EQ(c->error("sim.render", {{"sim", "nope"}}).at("code"), -32001);
}

TEST_F(Render, ScenarioRunWithAPicture) {
  auto c = connect();
  const json scenario{{"name", "two"}, {"duration", 1.0},
                      {"robots", {robot("a", "newton-euler", 0, 1, 1), robot("b", "newton-euler", 0, 1, -1)}}};
  const json result = c->result("scenario.run", {{"scenario", scenario}, {"render", {{"width", 200}, {"height", 100}}},
                                                 {"trajectory", false}});
  EXPECT_FALSE(result.contains("trajectories"));
  const render::Image image = render::decode_png(base64_decode(result.at("png")));
  EXPECT_EQ(image.width_px, 200);
  EXPECT_EQ(image.height_px, 100);
  EXPECT_GT(pixels_of(image, render::robot_colour(0)), 10u);
  EXPECT_GT(pixels_of(image, render::robot_colour(1)), 10u);
  const json bad = c->error("scenario.run", {{"scenario", scenario}, {"render", {{"width", 100000}}}});
  EXPECT_EQ(bad.at("code"), -32006);
}

}  // namespace
}  // namespace twomr::server::testing
