// The world's fixed elements: validation at the boundary, and the closest point of each element to
// a robot's centre, which is all the contact law needs of the geometry.
#include "twomr/robot/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"

namespace twomr::sim {
namespace {

constexpr std::size_t kArenaSides = 4;

void require_finite(const Point2& p, const std::string& field) {
  for (std::size_t k = 0; k < 2; ++k) {
    if (!std::isfinite(p[k])) throw InputError(field, field + " entry " + std::to_string(k) + " is not finite");
  }
}

double cross(const Point2& a, const Point2& b, const Point2& c) {
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

// Closest point of segment [a, b] to p.
Point2 closest_on_segment(const Point2& a, const Point2& b, const Point2& p) {
  const double ex = b[0] - a[0], ey = b[1] - a[1];
  const double length2 = ex * ex + ey * ey;
  double s = length2 > 0 ? ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / length2 : 0.0;
  s = std::clamp(s, 0.0, 1.0);
  return {a[0] + s * ex, a[1] + s * ey};
}

WorldProximity towards(const Point2& centre, const Point2& target, double sign) {
  const double dx = target[0] - centre[0], dy = target[1] - centre[1];
  const double d = std::hypot(dx, dy);
  WorldProximity p;
  p.distance_m = sign * d;
  // A centre exactly on the element has no direction to it; any fixed one keeps the result defined.
  if (d > 0) p.normal = {sign * dx / d, sign * dy / d};
  return p;
}

void check_name(const std::string& name, const std::string& field, std::set<std::string>& names) {
  if (name.empty()) throw InputError(field + ".name", field + ".name must not be empty");
  if (name == "arena") throw InputError(field + ".name", "the name 'arena' is the arena's");
  if (!names.insert(name).second) {
    throw InputError(field + ".name", "duplicate world element name '" + name + "': names identify elements in events");
  }
}

void check_law(const ContactLaw& law, const std::string& path) {
  auto positive = [&](double value, const char* name) {
    if (!(std::isfinite(value) && value > 0)) {
      throw InputError(path + "." + name, path + "." + name + " must be finite and > 0 (got " + format_number(value) + ")");
    }
  };
  positive(law.stiffness, "stiffness");
  positive(law.damping_s_m, "damping");
  positive(law.k_slip_s_m, "k_slip");
  if (!(std::isfinite(law.exponent) && law.exponent >= 1)) {
    throw InputError(path + ".exponent", path + ".exponent must be finite and >= 1 (got " + format_number(law.exponent) + ")");
  }
  if (!(std::isfinite(law.friction) && law.friction >= 0)) {
    throw InputError(path + ".friction", path + ".friction must be finite and >= 0 (got " + format_number(law.friction) + ")");
  }
}

}  // namespace

void validate_world(World& world, const std::string& path) {
  std::set<std::string> names;
  if (world.arena) {
    const auto& a = *world.arena;
    for (double v : a) {
      if (!std::isfinite(v)) throw InputError(path + ".arena", path + ".arena has a value that is not finite");
    }
    if (!(a[0] < a[2] && a[1] < a[3])) {
      throw InputError(path + ".arena", path + ".arena [x0, y0, x1, y1] needs x0 < x1 and y0 < y1");
    }
  }
  for (std::size_t i = 0; i < world.walls.size(); ++i) {
    const Wall& wall = world.walls[i];
    const std::string field = path + ".walls[" + std::to_string(i) + "]";
    check_name(wall.name, field, names);
    require_finite(wall.from, field + ".from");
    require_finite(wall.to, field + ".to");
    if (!(std::hypot(wall.to[0] - wall.from[0], wall.to[1] - wall.from[1]) > 0)) {
      throw InputError(field, field + " ('" + wall.name + "') has zero length: from and to are the same point");
    }
  }
  for (std::size_t i = 0; i < world.obstacles.size(); ++i) {
    Obstacle& obstacle = world.obstacles[i];
    const std::string field = path + ".obstacles[" + std::to_string(i) + "]";
    check_name(obstacle.name, field, names);
    if (obstacle.is_disc()) {
      require_finite(obstacle.center, field + ".disc.center");
      if (!(std::isfinite(obstacle.radius_m) && obstacle.radius_m > 0)) {
        throw InputError(field + ".disc.radius", field + ".disc.radius must be finite and > 0 (got " +
                                                     format_number(obstacle.radius_m) + ")");
      }
      continue;
    }
    auto& poly = obstacle.polygon;
    const std::string poly_field = field + ".polygon";
    if (poly.size() < 3) throw InputError(poly_field, poly_field + " needs at least 3 corners (got " + std::to_string(poly.size()) + ")");
    for (std::size_t k = 0; k < poly.size(); ++k) require_finite(poly[k], poly_field + "[" + std::to_string(k) + "]");
    double area2 = 0;
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const Point2& a = poly[k];
      const Point2& b = poly[(k + 1) % poly.size()];
      area2 += a[0] * b[1] - b[0] * a[1];
    }
    if (area2 < 0) std::reverse(poly.begin(), poly.end());
    // Convex and non-degenerate: every corner turns left, by a margin relative to the polygon's size.
    double scale = 0;
    for (const Point2& p : poly) scale = std::max({scale, std::abs(p[0] - poly[0][0]), std::abs(p[1] - poly[0][1])});
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const Point2& a = poly[k];
      const Point2& b = poly[(k + 1) % poly.size()];
      const Point2& c = poly[(k + 2) % poly.size()];
      if (!(cross(a, b, c) > 1e-12 * scale * scale)) {
        throw InputError(poly_field, poly_field + " ('" + obstacle.name + "') must be convex and non-degenerate: corner " +
                                         std::to_string((k + 1) % poly.size()) + " does not turn the same way as the others");
      }
    }
  }
  check_law(world.contact, path + ".contact");
}

std::size_t world_element_count(const World& world) {
  return (world.arena ? kArenaSides : 0) + world.walls.size() + world.obstacles.size();
}

const std::string& world_element_name(const World& world, std::size_t element) {
  static const std::string arena = "arena";
  if (world.arena) {
    if (element < kArenaSides) return arena;
    element -= kArenaSides;
  }
  if (element < world.walls.size()) return world.walls[element].name;
  return world.obstacles[element - world.walls.size()].name;
}

WorldProximity world_proximity(const World& world, std::size_t element, const Point2& c) {
  if (world.arena) {
    if (element < kArenaSides) {
      // A side is a half-plane: the distance is to its line, positive while the centre is inside.
      const auto& a = *world.arena;
      switch (element) {
        case 0: return {c[0] - a[0], {-1, 0}};
        case 1: return {a[2] - c[0], {1, 0}};
        case 2: return {c[1] - a[1], {0, -1}};
        default: return {a[3] - c[1], {0, 1}};
      }
    }
    element -= kArenaSides;
  }
  if (element < world.walls.size()) {
    const Wall& wall = world.walls[element];
    return towards(c, closest_on_segment(wall.from, wall.to, c), 1.0);
  }
  const Obstacle& obstacle = world.obstacles[element - world.walls.size()];
  if (obstacle.is_disc()) {
    WorldProximity p = towards(c, obstacle.center, 1.0);
    p.distance_m -= obstacle.radius_m;
    return p;
  }
  // Convex polygon: outside, the closest point of the boundary; inside, the nearest side, whose
  // outward normal points away from the way out.
  const auto& poly = obstacle.polygon;
  bool inside = true;
  double best = std::numeric_limits<double>::infinity();
  Point2 nearest{};
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const Point2& a = poly[k];
    const Point2& b = poly[(k + 1) % poly.size()];
    if (cross(a, b, c) < 0) inside = false;
    const Point2 q = closest_on_segment(a, b, c);
    const double d = std::hypot(q[0] - c[0], q[1] - c[1]);
    if (d < best) {
      best = d;
      nearest = q;
    }
  }
  return towards(c, nearest, inside ? -1.0 : 1.0);
}

}  // namespace twomr::sim
