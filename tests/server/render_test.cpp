// sim.render and scenario.run's picture: real PNGs of the real trajectories, and of the world
// they ran in (the walls and obstacles where the same scene's layout puts them).
#include "server_test_util.hpp"

#include <cstdint>
#include <fstream>

#include "render_test_util.hpp"
#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scene/tracks.hpp"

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

// Dark text pixels in the rows above the first row of the frame (the title's band).
std::size_t title_band_ink(const render::Image& image) {
  int frame_row = -1;
  for (int y = 0; y < image.height_px && frame_row < 0; ++y) {
    const std::uint8_t* p = image.at(image.width_px / 2, y);
    if (p[0] == render::style::frame.r && p[1] == render::style::frame.g && p[2] == render::style::frame.b) frame_row = y;
  }
  std::size_t n = 0;
  for (int y = 0; y + 2 < frame_row; ++y) {
    for (int x = 0; x < image.width_px; ++x) {
      if (image.at(x, y)[0] < 120) ++n;
    }
  }
  return n;
}

TEST_F(Render, TitleAndOneGivenSide) {
  auto c = connect();
  // A straight run: a scene much longer than wide.
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, -1)}}}));
  c->result("sim.step", {{"sim", sim}, {"dt", 2.0}});
  // The simulation has no name, so there is no title unless one is asked for.
  const json plain = c->result("sim.render", {{"sim", sim}, {"width", 400}, {"height", 400}});
  const json titled = c->result("sim.render", {{"sim", sim}, {"width", 400}, {"height", 400}, {"title", "straight run"}});
  EXPECT_EQ(title_band_ink(render::decode_png(base64_decode(plain.at("png")))), 0u);
  EXPECT_GT(title_band_ink(render::decode_png(base64_decode(titled.at("png")))), 30u);
  // Only one side given: the other follows the scene, and the result says which size it is.
  const json by_height = c->result("sim.render", {{"sim", sim}, {"height", 300}});
  const json by_width = c->result("sim.render", {{"sim", sim}, {"width", 300}});
  const render::Image a = render::decode_png(base64_decode(by_height.at("png")));
  const render::Image b = render::decode_png(base64_decode(by_width.at("png")));
  EXPECT_EQ(by_height.at("height"), 300);
  EXPECT_EQ(by_height.at("width"), a.width_px);
  EXPECT_EQ(a.height_px, 300);
  EXPECT_EQ(by_width.at("width"), 300);
  EXPECT_EQ(by_width.at("height"), b.height_px);
  EXPECT_EQ(b.width_px, 300);
  EXPECT_NE(a.width_px, 300);
  EXPECT_EQ(a.width_px > 300, b.height_px < 300) << "a wide scene is wide both ways, a tall one tall";
  // A title that is not a string names the field, in both methods.
  EXPECT_EQ(c->error("sim.render", {{"sim", sim}, {"title", 5}}).at("data"), "title");
  const json scenario{{"name", "one"}, {"duration", 0.5}, {"robots", {robot("a", "newton-euler", 0, 1, -1)}}};
  EXPECT_EQ(c->error("scenario.run", {{"scenario", scenario}, {"render", {{"title", false}}}}).at("data"), "render.title");
  const json run = c->result("scenario.run", {{"scenario", scenario}, {"render", {{"width", 300}, {"height", 300}, {"title", "caption"}}},
                                              {"trajectory", false}});
  const render::Image picture = render::decode_png(base64_decode(run.at("png")));
  EXPECT_EQ(picture.height_px, 300);
  EXPECT_GT(title_band_ink(picture), 30u);
  // Only one side given: the picture follows the scene (a straight run is far from square).
  const json sized = c->result("scenario.run", {{"scenario", scenario}, {"render", {{"height", 300}}}, {"trajectory", false}});
  const render::Image one_side = render::decode_png(base64_decode(sized.at("png")));
  EXPECT_EQ(one_side.height_px, 300);
  EXPECT_NE(one_side.width_px, 300);
}

json load_scenario(const std::string& name) {
  std::ifstream in(std::string(TWOMR_SOURCE_DIR) + "/scenarios/" + name + ".json");
  if (!in) throw std::runtime_error("cannot open scenario " + name);
  return json::parse(in);
}

// The server's picture against the layout of the same scene drawn here: the world's elements are
// where that layout puts them, and the fitted view holds them all.
void ExpectWorldDrawn(const render::Image& image, const render::Scene& scene, const std::string& title, int size_px) {
  render::RenderRequest request;
  request.width_px = request.height_px = size_px;
  request.title = title;
  const render::Layout layout = render::Renderer().layout(request, scene);
  ASSERT_EQ(image.width_px, layout.width_px);
  EXPECT_TRUE(render::testing::WindowHoldsWorld(layout, scene.world));
  EXPECT_EQ(render::testing::MissingWorld(image, layout, scene.world), std::vector<std::string>{});
}

TEST_F(Render, SimRenderAndScenarioRunDrawTheWorld) {
  auto c = connect();
  // sim.create with the arena swarm's robots and world, a few samples on.
  json arena = load_scenario("arena-swarm");
  arena.erase("duration");
  arena.erase("description");
  const std::string sim = sim_of(c->result("sim.create", arena));
  c->result("sim.step", {{"sim", sim}, {"dt", 0.1}});
  const json picture = c->result("sim.render", {{"sim", sim}, {"width", 600}, {"height", 600}});
  sim::Simulation here(sim::parse_simulation_config(arena));
  here.advance_to(0.1);
  const render::Scene arena_scene = render::scene_from(here);
  ASSERT_FALSE(arena_scene.world.empty());
  ExpectWorldDrawn(render::decode_png(base64_decode(picture.at("png"))), arena_scene, here.name(), 600);

  // scenario.run of the head-on corridor with a picture.
  json head_on = load_scenario("head-on");
  head_on["duration"] = 0.5;
  const json run = c->result("scenario.run", {{"scenario", head_on}, {"render", {{"width", 500}, {"height", 500}}},
                                              {"trajectory", false}});
  const sim::Scenario scenario = sim::parse_scenario(head_on);
  const render::Scene corridor = render::scene_from(sim::run_scenario(scenario), scenario);
  ASSERT_EQ(corridor.world.walls.size(), 2u);
  ExpectWorldDrawn(render::decode_png(base64_decode(run.at("png"))), corridor, scenario.config.name, 500);
}

}  // namespace
}  // namespace twomr::server::testing
