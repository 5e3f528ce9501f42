// The bond graph's right-hand side against the equations of motion of docs/model.md "Equations of motion", written
// out here term by term, at many states (random, and near rolling where the arctan friction is
// steep). The bond-graph states are the momenta of its I elements and the pose integrals, so the
// comparison is done on momentum rates:
//   p_x = m vx:      dp_x/dt = Fx + m omega vy
//   p_y = m vy:      dp_y/dt = Fy - m omega vx
//   p_theta = Iz w:  dp_theta/dt = tau_z
//   motor shaft i, p = (Jm + Jw/N^2) * N phidot_i:
//                    dp/dt = (J_eq phiddot_i) / N = (tau_w,i - b_eq phidot_i + rw f_w,i) / N
//   armature i, p = La i_i:  dp/dt = V_i - Ra i_i - kt N phidot_i,  tau_w,i = N kt i_i
//   pose:            Xdot = cos(theta) vx - sin(theta) vy,  Ydot = sin(theta) vx + cos(theta) vy,
//                    thetadot = omega
// with Fx = -sum(f_w,i d_i,x + f_r,i u_i,x) - beta_x vx, Fy likewise, tau_z = -L sum f_w,i - beta_w w,
// s_w,i = d_i.v + L w - rw phidot_i, s_r,i = u_i.v, f = mu N (2/pi) atan(k s), N = m g / 3.
// This pins a disagreement to one equation and one term, which a trajectory comparison cannot.
//
// Tolerance: the two sides are the same real numbers computed in different orders, so they differ
// by rounding only. The reference side carries a first-order bound on its own rounding error
// (every operation adds eps of its result; errors propagate through products, and through the
// friction law with its slope mu N (2/pi) k / (1 + (k s)^2), which amplifies the slip's rounding by
// up to ~5e3 N/(m/s)). The bond graph's rounding is of the same size, so we allow kRoundingFactor =
// 16 times the reference's bound: tight enough that any wrong term, sign or factor (O(1) of the
// term) fails, loose enough for a differently ordered evaluation.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "twomr/robot/robot.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

namespace twomr::sim {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kRoundingFactor = 16.0;

// A computed value with a bound on its accumulated rounding error.
struct Bounded {
  double v = 0;
  double err = 0;
};
Bounded Exact(double v) { return {v, 0}; }
Bounded Rounded(double v) { return {v, kEps * std::abs(v)}; }  // one rounding already in it
Bounded operator+(Bounded a, Bounded b) {
  const double s = a.v + b.v;
  return {s, a.err + b.err + kEps * std::abs(s)};
}
Bounded operator-(Bounded a, Bounded b) { return a + Bounded{-b.v, b.err}; }
Bounded operator-(Bounded a) { return {-a.v, a.err}; }
Bounded operator*(Bounded a, Bounded b) {
  const double p = a.v * b.v;
  return {p, std::abs(a.v) * b.err + std::abs(b.v) * a.err + kEps * std::abs(p)};
}
Bounded operator/(Bounded a, double c) {
  const double q = a.v / c;
  return {q, a.err / std::abs(c) + kEps * std::abs(q)};
}

// f = saturation (2/pi) atan(k s), with the slope carrying the slip's error into the force.
Bounded Friction(double saturation_N, double k, Bounded slip) {
  const double ks = k * slip.v;
  const double f = saturation_N * (2.0 / std::numbers::pi) * std::atan(ks);
  const double slope = saturation_N * (2.0 / std::numbers::pi) * k / (1.0 + ks * ks);
  return {f, slope * (slip.err + kEps * std::abs(slip.v)) + 4 * kEps * std::abs(f)};
}

// docs/model.md "Geometry" from the wheel angles; cos/sin are correctly rounded to within an ulp or two.
struct Geometry {
  std::array<std::array<Bounded, 2>, 3> d, u;
  Geometry() {
    const std::array<double, 3> alpha_deg = {90.0, 210.0, 330.0};
    for (std::size_t i = 0; i < 3; ++i) {
      const double a = alpha_deg[i] * std::numbers::pi / 180.0;
      // The angle itself is rounded (a few eps of pi), which moves cos and sin by as much.
      const double e = 8 * kEps;
      d[i] = {Bounded{-std::sin(a), e}, Bounded{std::cos(a), e}};
      u[i] = {Bounded{std::cos(a), e}, Bounded{std::sin(a), e}};
    }
  }
};

// Deterministic uniform numbers (a 64-bit LCG), the same on every platform.
class Uniform {
 public:
  explicit Uniform(std::uint64_t seed) : state_(seed) {}
  double operator()(double lo, double hi) {
    state_ = state_ * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state_ >> 11) * 0x1.0p-53;
  }

 private:
  std::uint64_t state_;
};

struct Physical {
  double vx, vy, omega, X, Y, theta;
  std::array<double, 3> phidot, current;
};

class TwomrEquations : public testing::TestWithParam<Drive> {};

TEST_P(TwomrEquations, BondGraphRhsIsModelSection3) {
  const Drive drive = GetParam();
  const bool voltage = drive == Drive::voltage;
  RobotParams p;
  auto robot = make_bond_graph_robot(drive, p);
  const std::vector<std::string> names = robot->state_names();
  std::map<std::string, std::size_t> index;
  for (std::size_t n = 0; n < names.size(); ++n) index[names[n]] = n;

  // The inertances of the I elements are those of docs/model.md "Bond graph".
  std::map<std::string, double> inertance;
  const nlohmann::json described = describe_twomr_bond_graph(drive, p);
  for (const nlohmann::json& e : described.at("elements")) {
    if (e.at("kind") == "I") inertance[e.at("name").get<std::string>()] = e.at("inertance").get<double>();
  }
  const double shaft_inertia = p.Jm + p.Jw / (p.N * p.N);
  ASSERT_DOUBLE_EQ(inertance.at("m_x"), p.m);
  ASSERT_DOUBLE_EQ(inertance.at("m_y"), p.m);
  ASSERT_DOUBLE_EQ(inertance.at("Iz"), p.Iz);
  for (int w = 1; w <= 3; ++w) {
    ASSERT_DOUBLE_EQ(inertance.at("Jm" + std::to_string(w)), shaft_inertia);
    if (voltage) {
      ASSERT_DOUBLE_EQ(inertance.at("La" + std::to_string(w)), p.La);
    }
  }
  auto wheel = [](const std::string& base, std::size_t i) { return base + std::to_string(i + 1); };

  static const Geometry g;
  const double weight_share_N = p.m * p.g / 3.0;
  const double b_eq = p.N * p.N * p.Bm;
  Uniform uniform(voltage ? 20261213 : 4242);
  int checked = 0;
  for (int sample = 0; sample < 40; ++sample) {
    const bool near_rolling = sample % 2 == 1;
    Physical s;
    s.vx = uniform(-1.0, 1.0);
    s.vy = uniform(-1.0, 1.0);
    s.omega = uniform(-6.0, 6.0);
    s.X = uniform(-3.0, 3.0);
    s.Y = uniform(-3.0, 3.0);
    s.theta = uniform(-4.0, 4.0);
    for (std::size_t i = 0; i < 3; ++i) {
      const double rolling = (g.d[i][0].v * s.vx + g.d[i][1].v * s.vy + p.L * s.omega) / p.rw;
      // Near rolling: slips within +-3 mm/s, across the steep part of the arctan (1/k = 1 mm/s).
      s.phidot[i] = near_rolling ? rolling + uniform(-3e-3, 3e-3) / p.rw : uniform(-60.0, 60.0);
      s.current[i] = voltage ? uniform(-8.0, 8.0) : 0.0;
    }
    const Vec3 input = voltage ? Vec3{uniform(-12, 12), uniform(-12, 12), uniform(-12, 12)}
                               : Vec3{uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(-1.5, 1.5)};
    robot->set_input(input);

    std::vector<double> x(names.size(), 0.0);
    x[index.at("m_x")] = p.m * s.vx;
    x[index.at("m_y")] = p.m * s.vy;
    x[index.at("Iz")] = p.Iz * s.omega;
    for (std::size_t i = 0; i < 3; ++i) {
      x[index.at(wheel("Jm", i))] = shaft_inertia * p.N * s.phidot[i];
      if (voltage) x[index.at(wheel("La", i))] = p.La * s.current[i];
    }
    x[index.at("X")] = s.X;
    x[index.at("Y")] = s.Y;
    x[index.at("theta")] = s.theta;
    std::vector<double> xdot(x.size());
    robot->rhs(0.0, x, xdot);

    // The observed flows are the state divided by the inertances: the physical values up to
    // rounding, and the reference below starts from them (as the bond graph does).
    const RobotObservation o = robot->observe(0.0, x);
    const Bounded vx = Rounded(o.velocity[0]), vy = Rounded(o.velocity[1]), omega = Rounded(o.velocity[2]);
    ASSERT_NEAR(o.velocity[0], s.vx, 4 * kEps * std::abs(s.vx));
    ASSERT_NEAR(o.wheel_speed_rad_s[2], s.phidot[2], 8 * kEps * std::abs(s.phidot[2]));

    Bounded Fx = -Exact(p.beta_x) * vx, Fy = -Exact(p.beta_y) * vy, tau_z = -Exact(p.beta_w) * omega;
    std::array<Bounded, 3> shaft_rate;
    std::array<Bounded, 3> armature_rate;
    for (std::size_t i = 0; i < 3; ++i) {
      const Bounded phidot = Rounded(o.wheel_speed_rad_s[i]);
      const Bounded s_w = g.d[i][0] * vx + g.d[i][1] * vy + Exact(p.L) * omega - Exact(p.rw) * phidot;
      const Bounded s_r = g.u[i][0] * vx + g.u[i][1] * vy;
      const Bounded f_w = Friction(p.mu_w * weight_share_N, p.k_slip, s_w);
      const Bounded f_r = Friction(p.mu_r * weight_share_N, p.k_slip, s_r);
      Fx = Fx - (f_w * g.d[i][0] + f_r * g.u[i][0]);
      Fy = Fy - (f_w * g.d[i][1] + f_r * g.u[i][1]);
      tau_z = tau_z - Exact(p.L) * f_w;
      const Bounded current = Rounded(o.current_A[i]);
      const Bounded tau_w = voltage ? Exact(p.N * p.kt) * current : Exact(input[i]);
      shaft_rate[i] = (tau_w - Exact(b_eq) * phidot + Exact(p.rw) * f_w) / p.N;
      armature_rate[i] = Exact(input[i]) - Exact(p.Ra) * current - Exact(p.kt * p.N) * phidot;
      EXPECT_NEAR(o.slip_m_s[i], s_w.v, kRoundingFactor * s_w.err) << "slip of wheel " << i + 1;
    }
    const Bounded c = Rounded(std::cos(x[index.at("theta")])), sn = Rounded(std::sin(x[index.at("theta")]));
    const std::vector<std::pair<std::string, Bounded>> expected = {
        {"m_x", Fx + Exact(p.m) * omega * vy},
        {"m_y", Fy - Exact(p.m) * omega * vx},
        {"Iz", tau_z},
        {"X", c * vx - sn * vy},
        {"Y", sn * vx + c * vy},
        {"theta", omega},
    };
    auto check = [&](const std::string& state, const Bounded& want) {
      const double got = xdot[index.at(state)];
      // The floor covers the terms that cancel to exactly zero in one evaluation and not the other.
      const double bound = kRoundingFactor * want.err + 1e-300;
      EXPECT_NEAR(got, want.v, bound) << "d(" << state << ")/dt at sample " << sample
                                      << (near_rolling ? " (near rolling)" : "");
      ++checked;
    };
    for (const auto& [state, want] : expected) check(state, want);
    for (std::size_t i = 0; i < 3; ++i) {
      check(wheel("Jm", i), shaft_rate[i]);
      if (voltage) check(wheel("La", i), armature_rate[i]);
    }
  }
  EXPECT_EQ(checked, 40 * (voltage ? 12 : 9));
}

INSTANTIATE_TEST_SUITE_P(Twomr, TwomrEquations, testing::Values(Drive::torque, Drive::voltage),
                         [](const testing::TestParamInfo<Drive>& info) { return to_string(info.param); });

}  // namespace
}  // namespace twomr::sim
