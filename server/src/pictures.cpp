#include "pictures.hpp"

namespace twomr::server {

namespace {
render::RenderOptions options_for(int max_image_px) {
  render::RenderOptions options;
  options.limits.max_width_px = max_image_px;
  options.limits.max_height_px = max_image_px;
  return options;
}

sim::RobotParams resolved_params(const sim::RobotSpec& spec) {
  sim::RobotParams params = sim::preset(spec.preset);
  for (const auto& [name, value] : spec.params) params.set(name, value);
  return params;
}
}  // namespace

Pictures::Pictures(int max_image_px) : renderer_(options_for(max_image_px)) {}

std::vector<render::RobotTrack> Pictures::tracks(const sim::Simulation& simulation) {
  std::vector<render::RobotTrack> out;
  for (const auto& trajectory : simulation.trajectories()) {
    render::RobotTrack track;
    track.id = trajectory.id;
    track.x_m = trajectory.x_m;
    track.y_m = trajectory.y_m;
    track.theta_rad = trajectory.theta_rad;
    const sim::RobotParams params = resolved_params(simulation.robot_spec(trajectory.id));
    track.wheel_distance_m = params.L;
    track.wheel_radius_m = params.rw;
    out.push_back(std::move(track));
  }
  return out;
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
