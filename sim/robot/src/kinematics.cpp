#include "twomr/robot/kinematics.hpp"

#include <cmath>
#include <numbers>

namespace twomr::sim {
namespace {

constexpr double kHalfSqrt3 = std::numbers::sqrt3 / 2;

}  // namespace

Vec3 inverse_kinematics(const RobotParams& p, const Vec3& v) {
  const double spin = p.L * v[2];
  return {(-v[0] + spin) / p.rw, (0.5 * v[0] - kHalfSqrt3 * v[1] + spin) / p.rw,
          (0.5 * v[0] + kHalfSqrt3 * v[1] + spin) / p.rw};
}

Vec3 forward_kinematics(const RobotParams& p, const Vec3& w) {
  const double v1 = p.rw * w[0], v2 = p.rw * w[1], v3 = p.rw * w[2];
  return {(-2 * v1 + v2 + v3) / 3, (v3 - v2) / std::numbers::sqrt3, (v1 + v2 + v3) / (3 * p.L)};
}

Vec3 world_to_body(const Vec3& v, double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  return {c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]};
}

Vec3 body_to_world(const Vec3& v, double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  return {c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]};
}

double wrap_angle(double a) {
  const double wrapped = std::remainder(a, 2 * std::numbers::pi);
  return wrapped <= -std::numbers::pi ? wrapped + 2 * std::numbers::pi : wrapped;
}

}  // namespace twomr::sim
