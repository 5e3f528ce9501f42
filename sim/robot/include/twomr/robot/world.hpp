#pragma once
// The world robots can touch (docs/model.md "Contact between bodies"): an optional rectangular
// arena, walls (segments), obstacles (discs and convex polygons), all fixed, in metres in the world
// frame, and the parameters of the contact law. Plain data: a World is copied into every
// simulation that has one and exported as it is.
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace twomr::sim {

using Point2 = std::array<double, 2>;  // [x m, y m], world frame

// Hunt-Crossley normal force and smoothed Coulomb friction along the tangent:
//   F_n = k delta^n (1 + c delta_dot), never negative (zero when the bodies separate faster than 1/c),
//   F_t = mu F_n (2/pi) atan(k_t s_t),
// with delta the overlap of the footprints (m) and s_t the tangential slip at the contact point.
struct ContactLaw {
  double stiffness = 1.0e7;  // k (N/m^n): a 9.5 kg robot at 1 m/s into a wall sinks in about 3 mm
  double exponent = 1.5;     // n (-): Hertz's exponent for discs
  double damping_s_m = 0.2;  // c (s/m): Hunt-Crossley's dissipation per unit approach speed
  double friction = 0.3;     // mu (-): tangential Coulomb coefficient between bodies
  double k_slip_s_m = 1000;  // k_t (s/m): sharpness of the arctangent, as the wheels' k_slip
};

struct Wall {
  std::string name;
  Point2 from{}, to{};  // end points (m); a wall is a segment, touched from either side
};

struct Obstacle {
  std::string name;
  // A disc (polygon empty) or a convex polygon of at least 3 corners, counter-clockwise.
  Point2 center{};
  double radius_m = 0;
  std::vector<Point2> polygon;
  bool is_disc() const { return polygon.empty(); }
};

struct World {
  std::optional<std::array<double, 4>> arena;  // [x0, y0, x1, y1] (m), x0 < x1, y0 < y1: robots stay inside
  std::vector<Wall> walls;
  std::vector<Obstacle> obstacles;
  ContactLaw contact;
};

// The closest point of a fixed element to a robot's centre, seen from the robot: `normal` is the
// unit direction from the centre towards the element and `distance_m` the distance along it,
// negative when the centre is inside the element (a polygon, a disc, or beyond an arena side).
struct WorldProximity {
  double distance_m = 0;
  Point2 normal{1, 0};
};

// Checks the world: names non-empty and unique, numbers finite, walls of non-zero length, discs of
// positive radius, polygons convex, non-degenerate and counter-clockwise (a clockwise one is
// reversed), the arena non-empty, the law's parameters positive (friction may be zero, exponent >= 1).
// Throws InputError naming the element, e.g. "world.walls[2]" or "world.obstacles[0].polygon".
// `path` is where the world sits in the input ("world").
void validate_world(World& world, const std::string& path = "world");

// Element i of the world as a proximity query: the arena (if any) is element 0, split into its
// four sides, then the walls, then the obstacles. element_count and element_name follow that order.
std::size_t world_element_count(const World& world);
const std::string& world_element_name(const World& world, std::size_t element);  // "arena" for a side
WorldProximity world_proximity(const World& world, std::size_t element, const Point2& centre);

}  // namespace twomr::sim
