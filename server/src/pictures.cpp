#include "pictures.hpp"

#include "twomr/scene/tracks.hpp"

namespace twomr::server {

namespace {
render::RenderOptions options_for(int max_image_px) {
  render::RenderOptions options;
  options.limits.max_width_px = max_image_px;
  options.limits.max_height_px = max_image_px;
  return options;
}

}  // namespace

Pictures::Pictures(int max_image_px) : renderer_(options_for(max_image_px)) {}

std::vector<render::RobotTrack> Pictures::tracks(const sim::Simulation& simulation) {
  return render::tracks_from(simulation);
}

std::string Pictures::png(const PictureRequest& request, const std::vector<render::RobotTrack>& tracks) const {
  render::RenderRequest r;
  r.width_px = request.size.width_px;
  r.height_px = request.size.height_px;
  r.window_m = request.window_m;
  r.robots = request.robots;
  r.title = request.title;
  const std::vector<std::uint8_t> bytes = renderer_.render_png(r, tracks);
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace twomr::server
