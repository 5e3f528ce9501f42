#pragma once
// The TWOMR as the rest of twomr sees it: parameters (docs/model.md "Parameters"), the two drives, the two
// model kinds (bond graph, Newton-Euler) behind one interface, and the observable robot state.
#include <array>
#include <map>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "twomr/core/errors.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/ode/ode_system.hpp"

namespace twomr::sim {

// Parameters by the names of docs/model.md "Parameters"; SI units.
struct RobotParams {
  double m = 9.5;         // body mass (kg)
  double Iz = 0.17;       // body yaw inertia (kg m^2)
  double L = 0.05;        // wheel distance from the centre (m)
  double mu_w = 0.26;     // friction coefficient along the wheel (-)
  double mu_r = 0.09;     // friction coefficient along the rollers (-)
  double g = 9.81;        // gravity (m/s^2)
  double k_slip = 1000;   // arctan sharpness of the smoothed Coulomb law (s/m)
  double rw = 0.04;       // wheel radius (m)
  double N = 16;          // gear ratio, motor speed / wheel speed (-)
  double Jm = 1.0e-5;     // rotor inertia (kg m^2)
  double Jw = 2.4e-4;     // wheel inertia about its axle (kg m^2)
  double Bm = 5.0e-6;     // motor shaft viscous friction (N m s/rad)
  double La = 5.0e-4;     // armature inductance (H)
  double Ra = 1.3;        // armature resistance (Ohm)
  double kt = 0.04;       // torque and back-EMF constant (N m/A = V s/rad)
  double beta_x = 1.0;    // body viscous friction along x (N s/m)
  double beta_y = 1.0;    // body viscous friction along y (N s/m)
  double beta_w = 0.1;    // body viscous friction in yaw (N m s/rad)
  // Actuator limits, as a motor driver enforces them (docs/model.md "Actuator limits"): the models
  // never see them; Simulation clips every input to them.
  double V_max = 12.0;    // supply voltage: the largest armature voltage magnitude (V)
  double I_max = 5.0;     // motor current limit (A): in torque drive |tau| <= N kt I_max (N m)

  // Named access in the order of docs/model.md "Parameters".
  static const std::vector<std::string>& names();
  double get(const std::string& name) const;          // throws InputError(name) if unknown
  void set(const std::string& name, double value);     // throws InputError(name) if unknown
  std::map<std::string, double> to_map() const;
  // The rules of docs/model.md "Parameters", written only here: throws InputError(field_prefix + name) for
  // a non-finite value, or a non-positive one where the parameter must be positive (beta_*, Bm and
  // Jw may be zero).
  void validate(const std::string& field_prefix = "") const;
};

// RobotParams that passed RobotParams::validate. check() is the only way to make one, so whatever
// takes a ValidRobotParams (make_robot_model, Simulation's robots) has nothing left to reject.
class ValidRobotParams {
 public:
  ValidRobotParams() = default;  // the paper preset, valid by construction
  static ValidRobotParams check(const RobotParams& params, const std::string& field_prefix = "");
  const RobotParams& get() const { return params_; }
  operator const RobotParams&() const { return params_; }
  const RobotParams* operator->() const { return &params_; }

 private:
  explicit ValidRobotParams(const RobotParams& params) : params_(params) {}
  RobotParams params_;
};

// Named presets; "paper" is docs/model.md "Parameters". Throws InputError("preset") listing the presets
// if unknown.
const std::map<std::string, RobotParams>& presets();
const RobotParams& preset(const std::string& name);

// A preset with overrides by name, validated: the one way user input becomes robot parameters.
// Errors name fields under `path` ("robots[1]" gives "robots[1].preset", "robots[1].params.m";
// "" gives "preset", "params.m"); an unknown preset or parameter lists the valid ones.
ValidRobotParams resolve_robot_params(const std::string& preset_name, const std::map<std::string, double>& overrides,
                                      const std::string& path = "");

enum class Drive { torque, voltage };
enum class ModelKind { bond_graph, newton_euler };
// The names users type, in enum order; parse_* throw InputError("drive" / "model") listing them.
const std::vector<std::string>& drive_names();
const std::vector<std::string>& model_kind_names();
Drive parse_drive(const std::string& text);
ModelKind parse_model_kind(const std::string& text);
std::string to_string(Drive drive);                  // "torque" | "voltage"
std::string to_string(ModelKind kind);               // "bond-graph" | "newton-euler"

using Pose = std::array<double, 3>;    // [X (m), Y (m), theta (rad)], world frame
using Vec3 = std::array<double, 3>;

struct EnergyState {
  double stored_J = 0;      // kinetic + magnetic energy now
  double supplied_J = 0;    // integral of source power since creation
  double dissipated_J = 0;  // integral of dissipated power since creation
};

// What docs/protocol.md calls a "Robot state" (without id and t, which the simulation adds).
struct RobotObservation {
  Pose pose{};                 // [X m, Y m, theta rad]
  Vec3 velocity{};             // [vx m/s, vy m/s, omega rad/s], body frame
  Vec3 wheel_speed_rad_s{};    // phi_dot_i of each wheel shaft
  Vec3 current_A{};            // armature currents; zero in torque drive
  Vec3 slip_m_s{};             // s_w,i along each wheel's drive direction
  EnergyState energy{};
  double supplied_power_W = 0;
  double dissipated_power_W = 0;
};

// What a trajectory keeps of each sample (docs/protocol.md "Trajectory").
struct RobotMotion {
  Pose pose{};               // [X m, Y m, theta rad]
  Vec3 velocity{};           // [vx m/s, vy m/s, omega rad/s], body frame
  Vec3 wheel_speed_rad_s{};  // phi_dot_i of each wheel shaft
};

// One robot as an ODE. The input is the wheel-shaft torque (N m) in torque drive or the armature
// voltage (V) in voltage drive, held constant until the next set_input.
class RobotModel : public OdeSystem {
 public:
  virtual Drive drive() const = 0;
  virtual ModelKind kind() const = 0;
  virtual const RobotParams& params() const = 0;
  virtual void set_input(const Vec3& input) = 0;
  virtual Vec3 input() const = 0;
  // State at rest at the given pose, with zero accumulated energy.
  virtual std::vector<double> initial_state(const Pose& pose) const = 0;
  virtual RobotObservation observe(double t, std::span<const double> x) = 0;
  // The motion part of observe(), bit-identical to it; models override it when it is cheaper than
  // the whole observation (a trajectory takes it at every sample).
  virtual RobotMotion observe_motion(double t, std::span<const double> x) {
    const RobotObservation o = observe(t, x);
    return {o.pose, o.velocity, o.wheel_speed_rad_s};
  }
};

// Builds a validated model; throws InputError naming the parameter at fault. Bond-graph robots of
// the same drive and parameter values (bit for bit) share one immutable compiled plan and each own
// only their inputs and workspace; the plan lives as long as a robot runs it, and the 8 plans made or
// reused last stay compiled after their last robot has gone, for the next simulation of the same
// robot (a batch of scenarios). Thread-safe.
std::unique_ptr<RobotModel> make_robot_model(ModelKind kind, Drive drive, const RobotParams& params);
// The same without a check: the parameters have passed one already.
std::unique_ptr<RobotModel> make_robot_model(ModelKind kind, Drive drive, const ValidRobotParams& params);
// The number of shared plans that robots made by make_robot_model run now (for tests, diagnostics).
std::size_t shared_model_count();
// The number of plans kept compiled for reuse (at most 8), whether robots run them or not.
std::size_t retained_model_count();
// Lets the retained plans go (those no robot runs are freed): a cold start for benchmarks and tests.
void release_retained_models();

// The CVODE kernels for the state sizes of the robot models, for whoever builds their Integrator.
const CvodeKernels& robot_cvode_kernels();

}  // namespace twomr::sim
