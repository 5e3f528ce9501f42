#include "pictures.hpp"

#include <new>

#include "twomr/render/errors.hpp"
#include "twomr/render/png.hpp"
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

render::Scene Pictures::scene(const sim::Simulation& simulation) { return render::scene_from(simulation); }

std::string Pictures::png(const PictureRequest& request, const render::Scene& scene) const {
  return draw(request, scene).png;
}

Picture Pictures::draw(const PictureRequest& request, const render::Scene& scene) const {
  render::RenderRequest r;
  r.width_px = request.size.width_px;
  r.height_px = request.size.height_px;
  // Only one side given: the scene chooses the other.
  if (request.size.height_given && !request.size.width_given) {
    r.canvas = render::RenderRequest::Canvas::width_from_scene;
  } else if (request.size.width_given && !request.size.height_given) {
    r.canvas = render::RenderRequest::Canvas::height_from_scene;
  }
  r.window_m = request.window_m;
  r.robots = request.robots;
  r.title = request.title;
  const render::Image image = renderer_.render_image(r, scene);
  std::vector<std::uint8_t> bytes;
  try {
    bytes = render::encode_png(image, renderer_.options().png);
  } catch (const std::bad_alloc&) {
    throw render::BackendError("memory", "out of memory while encoding PNG");
  }
  return Picture{image.width_px, image.height_px, std::string(bytes.begin(), bytes.end())};
}

}  // namespace twomr::server
