// Newton-Euler TWOMR in the world frame: the independent reference the bond graph is checked
// against (docs/model.md "Newton-Euler reference"; the paper's section 6). It shares no dynamics code with the bond
// graph path on purpose.
//
//   m Xddot = F_X,  m Yddot = F_Y,  Iz thetaddot = tau_z,   F = sum of wheel/roller friction + drag,
//   with every wheel direction rotated into the world frame: d_i^W = R(theta) d_i, u_i^W = R(theta) u_i,
//   v_d,i = d_i^W . V + L thetadot,  s_w,i = v_d,i - rw phidot_i,  s_r,i = u_i^W . V,
//   f_w,i = mu_w (m g / 3) (2/pi) atan(k s_w,i),  f_r,i likewise with mu_r,
//   F = -sum_i (f_w,i d_i^W + f_r,i u_i^W) - R(theta) diag(beta_x, beta_y) R(theta)^T V,
//   tau_z = -L sum_i f_w,i - beta_w thetadot,
//   J_eq phiddot_i = tau_w,i - b_eq phidot_i + rw f_w,i,
//   voltage drive: La di_i/dt = V_i - Ra i_i - kt N phidot_i,  tau_w,i = N kt i_i.
//
// States (torque drive 11, voltage drive 14):
//   0 X (m), 1 Y (m), 2 theta (rad), 3 Xdot (m/s), 4 Ydot (m/s), 5 thetadot (rad/s),
//   6..8 phidot_i (rad/s), [9..11 i_i (A), voltage drive only], then supplied_J and dissipated_J:
//   the integrals of the source power and of the dissipated power (docs/model.md "States and energy").
#include "newton_euler.hpp"

#include <array>
#include <cmath>
#include <numbers>

namespace twomr::sim {
namespace {

// docs/model.md "Geometry", written out so that the mirror pairs (wheel 2 <-> wheel 3) are exact in
// floating point: d_i = (-sin a_i, cos a_i), u_i = (cos a_i, sin a_i), a = 90, 210, 330 degrees.
constexpr double kHalfSqrt3 = 0.86602540378443864676;
constexpr std::array<std::array<double, 2>, 3> kDrive = {{{-1.0, 0.0}, {0.5, -kHalfSqrt3}, {0.5, kHalfSqrt3}}};
constexpr std::array<std::array<double, 2>, 3> kRoller = {{{0.0, 1.0}, {-kHalfSqrt3, -0.5}, {kHalfSqrt3, -0.5}}};

constexpr std::size_t kX = 0, kY = 1, kTheta = 2, kXdot = 3, kYdot = 4, kThetadot = 5, kWheel = 6,
                      kCurrent = 9;
constexpr std::size_t kMaxStates = 14;

class NewtonEulerRobot final : public RobotModel {
 public:
  NewtonEulerRobot(Drive drive, const RobotParams& params)
      : drive_(drive),
        params_(params),
        n_(drive == Drive::voltage ? 14 : 11),
        supplied_(drive == Drive::voltage ? 12 : 9),
        dissipated_(supplied_ + 1),
        wheel_force_scale_N_(params.mu_w * params.m * params.g / 3.0 * 2.0 / std::numbers::pi),
        roller_force_scale_N_(params.mu_r * params.m * params.g / 3.0 * 2.0 / std::numbers::pi),
        J_eq_(params.Jw + params.N * params.N * params.Jm),
        b_eq_(params.N * params.N * params.Bm) {}

  std::size_t state_size() const override { return n_; }
  Drive drive() const override { return drive_; }
  ModelKind kind() const override { return ModelKind::newton_euler; }
  const RobotParams& params() const override { return params_; }
  void set_input(const Vec3& input) override { input_ = input; }
  Vec3 input() const override { return input_; }
  bool has_jacobian() const override { return true; }

  std::vector<std::string> state_names() const override {
    std::vector<std::string> names = {"X", "Y", "theta", "Xdot", "Ydot", "thetadot",
                                      "phidot1", "phidot2", "phidot3"};
    if (drive_ == Drive::voltage) names.insert(names.end(), {"i1", "i2", "i3"});
    names.insert(names.end(), {"supplied_J", "dissipated_J"});
    return names;
  }

  // The energy integrals grow with the run and feed nothing back: a looser absolute floor for them
  // keeps step sizes set by the dynamics.
  double atol_scale(std::size_t index) const override {
    return index == supplied_ || index == dissipated_ ? 1e3 : 1.0;
  }

  std::vector<double> initial_state(const Pose& pose) const override {
    std::vector<double> x(n_, 0.0);
    x[kX] = pose[0];
    x[kY] = pose[1];
    x[kTheta] = pose[2];
    return x;
  }

  void rhs(double /*t*/, std::span<const double> x, std::span<double> xdot) override {
    const Evaluation e = evaluate(x);
    xdot[kX] = x[kXdot];
    xdot[kY] = x[kYdot];
    xdot[kTheta] = x[kThetadot];
    xdot[kXdot] = e.force_X_N / params_.m;
    xdot[kYdot] = e.force_Y_N / params_.m;
    xdot[kThetadot] = e.torque_z_Nm / params_.Iz;
    for (std::size_t i = 0; i < 3; ++i) {
      xdot[kWheel + i] = e.wheel_accel_rad_s2[i];
      if (drive_ == Drive::voltage) xdot[kCurrent + i] = e.current_rate_A_s[i];
    }
    xdot[supplied_] = e.supplied_power_W;
    xdot[dissipated_] = e.dissipated_power_W;
  }

  void jacobian(double /*t*/, std::span<const double> x, std::span<double> jac) override;

  BodyMotion body_motion(std::span<const double> x) const override {
    return {{x[kX], x[kY], x[kTheta]}, x[kXdot], x[kYdot], x[kThetadot]};
  }
  // m Xddot = F_X + F_contact,X, ...: the world-frame equations take the force as it is.
  void add_body_wrench(std::span<const double> /*x*/, std::span<double> xdot, double force_X_N, double force_Y_N,
                       double torque_z_Nm) const override {
    xdot[kXdot] += force_X_N / params_.m;
    xdot[kYdot] += force_Y_N / params_.m;
    xdot[kThetadot] += torque_z_Nm / params_.Iz;
  }
  // observe() reads the wheel speeds straight from the state; the rest of its evaluation is not needed.
  Vec3 wheel_speeds(double /*t*/, std::span<const double> x) override {
    return {x[kWheel], x[kWheel + 1], x[kWheel + 2]};
  }

  RobotObservation observe(double /*t*/, std::span<const double> x) override {
    const Evaluation e = evaluate(x);
    RobotObservation obs;
    obs.pose = {x[kX], x[kY], x[kTheta]};
    obs.velocity = {e.vx_m_s, e.vy_m_s, x[kThetadot]};
    double stored_J = 0.5 * params_.m * (x[kXdot] * x[kXdot] + x[kYdot] * x[kYdot]) +
                      0.5 * params_.Iz * x[kThetadot] * x[kThetadot];
    for (std::size_t i = 0; i < 3; ++i) {
      const double wheel = x[kWheel + i];
      obs.wheel_speed_rad_s[i] = wheel;
      obs.slip_m_s[i] = e.wheel_slip_m_s[i];
      stored_J += 0.5 * J_eq_ * wheel * wheel;
      if (drive_ == Drive::voltage) {
        const double current = x[kCurrent + i];
        obs.current_A[i] = current;
        stored_J += 0.5 * params_.La * current * current;
      }
    }
    obs.energy.stored_J = stored_J;
    obs.energy.supplied_J = x[supplied_];
    obs.energy.dissipated_J = x[dissipated_];
    obs.supplied_power_W = e.supplied_power_W;
    obs.dissipated_power_W = e.dissipated_power_W;
    return obs;
  }

 private:
  struct Evaluation {
    double vx_m_s = 0, vy_m_s = 0;  // body-frame velocity
    double force_X_N = 0, force_Y_N = 0, torque_z_Nm = 0;  // world-frame force, yaw torque
    std::array<double, 3> wheel_slip_m_s{}, wheel_accel_rad_s2{}, current_rate_A_s{};
    double supplied_power_W = 0, dissipated_power_W = 0;
  };

  // Wheel-shaft torque of wheel i: the command, or the motor's through the gear.
  double shaft_torque_Nm(std::span<const double> x, std::size_t i) const {
    return drive_ == Drive::torque ? input_[i] : params_.N * params_.kt * x[kCurrent + i];
  }

  Evaluation evaluate(std::span<const double> x) const {
    const RobotParams& p = params_;
    const double c = std::cos(x[kTheta]), s = std::sin(x[kTheta]);
    const double U = x[kXdot], W = x[kYdot], omega = x[kThetadot];
    Evaluation e;
    e.vx_m_s = c * U + s * W;
    e.vy_m_s = -s * U + c * W;
    for (std::size_t i = 0; i < 3; ++i) {
      const double dWx = c * kDrive[i][0] - s * kDrive[i][1], dWy = s * kDrive[i][0] + c * kDrive[i][1];
      const double uWx = c * kRoller[i][0] - s * kRoller[i][1], uWy = s * kRoller[i][0] + c * kRoller[i][1];
      const double wheel = x[kWheel + i];
      const double slip_wheel = dWx * U + dWy * W + p.L * omega - p.rw * wheel;
      const double slip_roller = uWx * U + uWy * W;
      const double f_wheel = wheel_force_scale_N_ * std::atan(p.k_slip * slip_wheel);
      const double f_roller = roller_force_scale_N_ * std::atan(p.k_slip * slip_roller);
      e.wheel_slip_m_s[i] = slip_wheel;
      e.force_X_N -= f_wheel * dWx + f_roller * uWx;
      e.force_Y_N -= f_wheel * dWy + f_roller * uWy;
      e.torque_z_Nm -= p.L * f_wheel;
      const double shaft = shaft_torque_Nm(x, i);
      e.wheel_accel_rad_s2[i] = (shaft - b_eq_ * wheel + p.rw * f_wheel) / J_eq_;
      e.dissipated_power_W += f_wheel * slip_wheel + f_roller * slip_roller + b_eq_ * wheel * wheel;
      if (drive_ == Drive::voltage) {
        const double current = x[kCurrent + i];
        e.current_rate_A_s[i] = (input_[i] - p.Ra * current - p.kt * p.N * wheel) / p.La;
        e.supplied_power_W += input_[i] * current;
        e.dissipated_power_W += p.Ra * current * current;
      } else {
        e.supplied_power_W += shaft * wheel;
      }
    }
    // Body drag is anisotropic in the body frame: R diag(beta_x, beta_y) R^T V.
    const double drag_x = p.beta_x * e.vx_m_s, drag_y = p.beta_y * e.vy_m_s;
    e.force_X_N -= c * drag_x - s * drag_y;
    e.force_Y_N -= s * drag_x + c * drag_y;
    e.torque_z_Nm -= p.beta_w * omega;
    e.dissipated_power_W += drag_x * e.vx_m_s + drag_y * e.vy_m_s + p.beta_w * omega * omega;
    return e;
  }

  Drive drive_;
  RobotParams params_;
  std::size_t n_;
  std::size_t supplied_, dissipated_;  // indices of the energy states
  double wheel_force_scale_N_;         // mu_w N (2/pi): f_w = scale * atan(k s_w)
  double roller_force_scale_N_;
  double J_eq_;  // Jw + N^2 Jm (kg m^2)
  double b_eq_;  // N^2 Bm (N m s/rad)
  Vec3 input_{};
};

// Hand-derived df/dx by the chain rule through the same intermediate quantities as evaluate();
// newton_euler_test checks it against central differences. Only theta, the velocities, the wheel
// speeds and the currents appear on the right-hand side, so the X, Y and energy columns are zero.
void NewtonEulerRobot::jacobian(double /*t*/, std::span<const double> x, std::span<double> jac) {
  using Gradient = std::array<double, kMaxStates>;
  const RobotParams& p = params_;
  const std::size_t n = n_;
  std::fill(jac.begin(), jac.end(), 0.0);
  auto J = [&](std::size_t row, std::size_t col) -> double& { return jac[col * n + row]; };

  const double c = std::cos(x[kTheta]), s = std::sin(x[kTheta]);
  const double U = x[kXdot], W = x[kYdot], omega = x[kThetadot];
  const double vx = c * U + s * W, vy = -s * U + c * W;
  Gradient force_X{}, force_Y{}, torque_z{}, supplied{}, dissipated{};

  J(kX, kXdot) = 1;
  J(kY, kYdot) = 1;
  J(kTheta, kThetadot) = 1;

  for (std::size_t i = 0; i < 3; ++i) {
    const std::size_t w = kWheel + i;
    const double dWx = c * kDrive[i][0] - s * kDrive[i][1], dWy = s * kDrive[i][0] + c * kDrive[i][1];
    const double uWx = c * kRoller[i][0] - s * kRoller[i][1], uWy = s * kRoller[i][0] + c * kRoller[i][1];
    const double wheel = x[w];
    const double slip_wheel = dWx * U + dWy * W + p.L * omega - p.rw * wheel;
    const double slip_roller = uWx * U + uWy * W;
    const double ks_w = p.k_slip * slip_wheel, ks_r = p.k_slip * slip_roller;
    const double f_wheel = wheel_force_scale_N_ * std::atan(ks_w);
    const double f_roller = roller_force_scale_N_ * std::atan(ks_r);
    const double df_wheel = wheel_force_scale_N_ * p.k_slip / (1 + ks_w * ks_w);     // df_w/ds_w
    const double df_roller = roller_force_scale_N_ * p.k_slip / (1 + ks_r * ks_r);  // df_r/ds_r

    // d(R d_i)/dtheta = (-dWy, dWx), likewise for u_i.
    Gradient slip_w{}, slip_r{};
    slip_w[kTheta] = -dWy * U + dWx * W;
    slip_w[kXdot] = dWx;
    slip_w[kYdot] = dWy;
    slip_w[kThetadot] = p.L;
    slip_w[w] = -p.rw;
    slip_r[kTheta] = -uWy * U + uWx * W;
    slip_r[kXdot] = uWx;
    slip_r[kYdot] = uWy;

    for (std::size_t k = 0; k < n; ++k) {
      const double dfw = df_wheel * slip_w[k], dfr = df_roller * slip_r[k];
      force_X[k] -= dfw * dWx + dfr * uWx;
      force_Y[k] -= dfw * dWy + dfr * uWy;
      torque_z[k] -= p.L * dfw;
      dissipated[k] += (df_wheel * slip_wheel + f_wheel) * slip_w[k] +
                       (df_roller * slip_roller + f_roller) * slip_r[k];
      J(w, k) += p.rw * dfw / J_eq_;
    }
    force_X[kTheta] -= f_wheel * -dWy + f_roller * -uWy;
    force_Y[kTheta] -= f_wheel * dWx + f_roller * uWx;
    J(w, w) -= b_eq_ / J_eq_;
    dissipated[w] += 2 * b_eq_ * wheel;

    if (drive_ == Drive::voltage) {
      const std::size_t a = kCurrent + i;
      J(w, a) += p.N * p.kt / J_eq_;
      J(a, w) = -p.kt * p.N / p.La;
      J(a, a) = -p.Ra / p.La;
      supplied[a] += input_[i];
      dissipated[a] += 2 * p.Ra * x[a];
    } else {
      supplied[w] += input_[i];
    }
  }

  // Drag: F_drag = -(c bx vx - s by vy, s bx vx + c by vy), with dvx/dtheta = vy, dvy/dtheta = -vx.
  const double bx = p.beta_x, by = p.beta_y;
  force_X[kTheta] -= -s * bx * vx + c * bx * vy - c * by * vy + s * by * vx;
  force_X[kXdot] -= bx * c * c + by * s * s;
  force_X[kYdot] -= (bx - by) * c * s;
  force_Y[kTheta] -= c * bx * vx + s * bx * vy - s * by * vy - c * by * vx;
  force_Y[kXdot] -= (bx - by) * s * c;
  force_Y[kYdot] -= bx * s * s + by * c * c;
  torque_z[kThetadot] -= p.beta_w;
  dissipated[kTheta] += 2 * bx * vx * vy - 2 * by * vy * vx;
  dissipated[kXdot] += 2 * bx * vx * c - 2 * by * vy * s;
  dissipated[kYdot] += 2 * bx * vx * s + 2 * by * vy * c;
  dissipated[kThetadot] += 2 * p.beta_w * omega;

  for (std::size_t k = 0; k < n; ++k) {
    J(kXdot, k) = force_X[k] / p.m;
    J(kYdot, k) = force_Y[k] / p.m;
    J(kThetadot, k) = torque_z[k] / p.Iz;
    J(supplied_, k) = supplied[k];
    J(dissipated_, k) = dissipated[k];
  }
}

}  // namespace

std::unique_ptr<RobotModel> make_newton_euler_robot(Drive drive, const RobotParams& params) {
  return std::make_unique<NewtonEulerRobot>(drive, params);
}

}  // namespace twomr::sim
