#pragma once
// The bridge to twomr_render: a simulation's trajectories and world become a Scene (taken on the
// simulation's strand, so the picture shows one consistent moment), and the picture is drawn
// wherever the caller likes (a worker, off the strand).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "twomr/protocol/requests.hpp"
#include "twomr/render/renderer.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::server {

struct PictureRequest {
  protocol::ImageSize size;
  std::optional<std::vector<std::string>> robots;
  std::optional<std::array<double, 4>> window_m;
  std::string title;
};

// A drawn picture and its size (which the scene chooses on one side when the request gave only
// the other).
struct Picture {
  int width_px = 0;
  int height_px = 0;
  std::string png;
};

class Pictures {
 public:
  explicit Pictures(int max_image_px);
  // Every robot's samples so far, with its wheel geometry, and the world's walls and obstacles.
  static render::Scene scene(const sim::Simulation& simulation);
  // PNG bytes; throws render::RenderError, which to_rpc_error (rpc_errors.hpp) answers (-32602, -32002,
  // -32006 or -32603).
  std::string png(const PictureRequest& request, const render::Scene& scene) const;
  Picture draw(const PictureRequest& request, const render::Scene& scene) const;

 private:
  render::Renderer renderer_;
};

}  // namespace twomr::server
