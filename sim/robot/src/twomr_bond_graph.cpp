// The TWOMR of docs/model.md "Bond graph", composed like the paper's word bond graph: per wheel a motor
// (electrical part and shaft), a gear and a wheel/ground contact with rollers; then the body's
// translation with its moving-frame gyrator, the yaw, and the pose. Nothing here writes an
// equation of motion: the engine derives them from the graph.
#include "twomr/robot/twomr_bond_graph.hpp"

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

// Wheel geometry of docs/model.md "Geometry", exact (alpha = 90, 210, 330 deg): drive directions d_i and
// roller (radial) directions u_i in the body frame.
constexpr double kHalfSqrt3 = 0.86602540378443864676;
constexpr double kDrive[3][2] = {{-1.0, 0.0}, {0.5, -kHalfSqrt3}, {0.5, kHalfSqrt3}};
constexpr double kRoller[3][2] = {{0.0, 1.0}, {-kHalfSqrt3, -0.5}, {kHalfSqrt3, -0.5}};

std::string n(const std::string& base, int wheel) { return base + std::to_string(wheel); }

// Armature circuit and motor shaft. In voltage drive: Se:V -> 1(i) with I:La, R:Ra, and GY:kt onto
// the shaft. The shaft carries the rotor and the wheel reflected through the gear (J_m + J_w/N^2),
// so that the wheel shaft needs no storage element of its own (which would be dependent).
void add_motor(BondGraph& g, int w, Drive drive, const RobotParams& p, WheelInertia wheel_inertia) {
  const std::string shaft = n("1_wm", w);
  g.one(shaft);
  g.i(n("Jm", w), wheel_inertia == WheelInertia::folded ? p.Jm + p.Jw / (p.N * p.N) : p.Jm)
      .bond(n("b_Jm", w), shaft, n("Jm", w));
  g.r(n("Bm", w), p.Bm).bond(n("b_Bm", w), shaft, n("Bm", w));
  if (drive == Drive::voltage) {
    const std::string circuit = n("1_i", w);
    g.add_input(n("V", w));
    g.mse(n("V", w), Signal::input(n("V", w)));
    g.one(circuit).bond(n("b_V", w), n("V", w), circuit);
    g.i(n("La", w), p.La).bond(n("b_La", w), circuit, n("La", w));
    g.r(n("Ra", w), p.Ra).bond(n("b_Ra", w), circuit, n("Ra", w));
    g.gy(n("kt", w), p.kt).bond(n("b_kt_in", w), circuit, n("kt", w)).bond(n("b_kt_out", w), n("kt", w), shaft);
  }
}

// Gear TF from the motor shaft to the wheel shaft: f_wheel = f_motor / N. In torque drive the
// commanded wheel-shaft torque acts here.
void add_gear(BondGraph& g, int w, Drive drive, const RobotParams& p, WheelInertia wheel_inertia) {
  const std::string wheel = n("1_phi", w);
  g.one(wheel);
  g.tf(n("N", w), 1.0 / p.N).bond(n("b_N_in", w), n("1_wm", w), n("N", w)).bond(n("b_N_out", w), n("N", w), wheel);
  if (wheel_inertia == WheelInertia::separate) g.i(n("Jw", w), p.Jw).bond(n("b_Jw", w), wheel, n("Jw", w));
  if (drive == Drive::torque) {
    g.add_input(n("tau", w));
    g.mse(n("tau", w), Signal::input(n("tau", w))).bond(n("b_tau", w), n("tau", w), wheel);
  }
}

// Wheel/ground contact. The contact junction 0(c) sums the body's velocity along the drive
// direction (d.v + L*omega, through TFs from the body's 1-junctions) minus the rim speed r_w*phi_dot
// (through TF:1/r_w to the wheel shaft); what remains is the slip s_w, taken by the smoothed Coulomb
// resistor. Along the roller axis, 0(a) collects u.v, the roller slip, with its own resistor.
// Zero direction components are no coupling and get no transformer.
void add_wheel_contact(BondGraph& g, int w, const RobotParams& p) {
  const int k = w - 1;
  const double normal_force_N = p.m * p.g / 3.0;
  const std::string contact = n("0_c", w);
  g.zero(contact);
  g.tf(n("rw", w), 1.0 / p.rw).bond(n("b_rw_in", w), contact, n("rw", w)).bond(n("b_rw_out", w), n("rw", w), n("1_phi", w));
  g.r(n("Rw", w), ResistorLaw::atan(p.mu_w * normal_force_N, p.k_slip)).bond(n("b_slip", w), contact, n("Rw", w));
  auto couple = [&](const std::string& tf, double modulus, const std::string& body, const std::string& junction) {
    if (modulus == 0) return;
    g.tf(tf, modulus).bond("b_" + tf + "_in", body, tf).bond("b_" + tf + "_out", tf, junction);
  };
  couple(n("dx", w), kDrive[k][0], "1_vx", contact);
  couple(n("dy", w), kDrive[k][1], "1_vy", contact);
  couple(n("dL", w), p.L, "1_w", contact);

  const std::string roller = n("0_a", w);
  g.zero(roller);
  g.r(n("Rr", w), ResistorLaw::atan(p.mu_r * normal_force_N, p.k_slip)).bond(n("b_roll", w), roller, n("Rr", w));
  couple(n("ux", w), kRoller[k][0], "1_vx", roller);
  couple(n("uy", w), kRoller[k][1], "1_vy", roller);
}

// Body translation in the moving frame: 1(vx), 1(vy) with I:m and viscous R; the frame's rotation
// couples them through MGY with modulus -m*omega (the flow of the yaw inertia's bond), which gives
// dp_x/dt = ... + m*omega*vy and dp_y/dt = ... - m*omega*vx.
void add_body(BondGraph& g, const RobotParams& p) {
  g.one("1_vx").i("m_x", p.m).bond("b_m_x", "1_vx", "m_x").r("beta_x", p.beta_x).bond("b_beta_x", "1_vx", "beta_x");
  g.one("1_vy").i("m_y", p.m).bond("b_m_y", "1_vy", "m_y").r("beta_y", p.beta_y).bond("b_beta_y", "1_vy", "beta_y");
  g.mgy("frame", Signal::flow("b_Iz", -p.m)).bond("b_frame_in", "1_vx", "frame").bond("b_frame_out", "frame", "1_vy");
}

void add_yaw(BondGraph& g, const RobotParams& p) {
  g.one("1_w").i("Iz", p.Iz).bond("b_Iz", "1_w", "Iz").r("beta_w", p.beta_w).bond("b_beta_w", "1_w", "beta_w");
}

// Pose: MTFs modulated by theta rotate the body flows into world velocities, summed at 0(X) and
// 0(Y); flow integrators (zero-effort, so they take no power) give X, Y and theta.
void add_pose(BondGraph& g, const Pose& pose) {
  g.zero("0_X").zero("0_Y");
  auto rotate = [&](const std::string& name, const std::string& body, const std::string& world,
                    Signal::Function f, double gain) {
    g.mtf(name, Signal::state("theta", f, gain)).bond("b_" + name + "_in", body, name).bond("b_" + name + "_out", name, world);
  };
  rotate("R_Xx", "1_vx", "0_X", Signal::Function::cos, 1.0);
  rotate("R_Xy", "1_vy", "0_X", Signal::Function::sin, -1.0);
  rotate("R_Yx", "1_vx", "0_Y", Signal::Function::sin, 1.0);
  rotate("R_Yy", "1_vy", "0_Y", Signal::Function::cos, 1.0);
  g.fi("X", pose[0]).bond("b_X", "0_X", "X");
  g.fi("Y", pose[1]).bond("b_Y", "0_Y", "Y");
  g.fi("theta", pose[2]).bond("b_theta", "1_w", "theta");
}

BondGraph assemble(Drive drive, const RobotParams& p, const Pose& pose,
                   WheelInertia wheel_inertia = WheelInertia::folded) {
  p.validate("params.");
  BondGraph g(std::string("twomr-") + (drive == Drive::torque ? "torque" : "voltage"));
  // Body and yaw first: the wheel subsystems attach to their junctions.
  add_body(g, p);
  add_yaw(g, p);
  for (int w = 1; w <= 3; ++w) {
    add_motor(g, w, drive, p, wheel_inertia);
    add_gear(g, w, drive, p, wheel_inertia);
    add_wheel_contact(g, w, p);
  }
  add_pose(g, pose);
  return g;
}

}  // namespace

// Everything robots with the same drive and parameters have in common: the compiled plan (graph,
// names, evaluation plans) and where the observed quantities live in it. Immutable once built.
struct BondGraphRobotPlan {
  BondGraphRobotPlan(Drive drive_, const RobotParams& params_)
      : drive(drive_), params(params_), plan(CompiledBondGraph::compile(assemble(drive_, params_, Pose{0, 0, 0}))) {
    // The lookups by name go through a throwaway instance: the plan's own accessors.
    const CompiledBondGraph probe(plan);
    const char* input_name = drive == Drive::torque ? "tau" : "V";
    for (int w = 0; w < 3; ++w) {
      input[w] = probe.input_index(n(input_name, w + 1));
      wheel_bond[w] = probe.bond_index(n("b_N_out", w + 1));
      slip_bond[w] = probe.bond_index(n("b_slip", w + 1));
      if (drive == Drive::voltage) current_bond[w] = probe.bond_index(n("b_La", w + 1));
    }
    vx_bond = probe.bond_index("b_m_x");
    vy_bond = probe.bond_index("b_m_y");
    w_bond = probe.bond_index("b_Iz");
    x = probe.state_index("X");
    y = probe.state_index("Y");
    theta = probe.state_index("theta");
    p_x = probe.state_index("m_x");
    p_y = probe.state_index("m_y");
    p_theta = probe.state_index("Iz");
    supplied = *probe.supplied_energy_index();
    dissipated = *probe.dissipated_energy_index();
    initial = probe.initial_state();
    const std::size_t motion_bonds[] = {vx_bond, vy_bond, w_bond, wheel_bond[0], wheel_bond[1], wheel_bond[2]};
    motion = probe.flow_probe(motion_bonds);
    wheels = probe.flow_probe(std::span<const std::size_t>(wheel_bond, 3));
  }

  Drive drive;
  RobotParams params;
  std::shared_ptr<const CompiledBondGraph::Plan> plan;
  std::vector<double> initial;  // the plan's initial state (pose zero)
  std::shared_ptr<const CompiledBondGraph::FlowProbe> motion;  // body and wheel speeds only
  std::shared_ptr<const CompiledBondGraph::FlowProbe> wheels;  // wheel speeds only (controller ticks)
  std::size_t input[3]{}, wheel_bond[3]{}, slip_bond[3]{}, current_bond[3]{};
  std::size_t vx_bond = 0, vy_bond = 0, w_bond = 0, x = 0, y = 0, theta = 0, supplied = 0, dissipated = 0;
  std::size_t p_x = 0, p_y = 0, p_theta = 0;  // momenta of I:m_x, I:m_y (body frame) and I:Iz
};

namespace {

// A robot owns its inputs and the plan's workspace; the rest is its shared BondGraphRobotPlan.
class BondGraphRobot final : public RobotModel {
 public:
  explicit BondGraphRobot(std::shared_ptr<const BondGraphRobotPlan> shared)
      : shared_(std::move(shared)), s_(*shared_), plan_(s_.plan) {}

  const BondGraphRobotPlan* shared() const { return shared_.get(); }

  std::size_t state_size() const override { return plan_.state_size(); }
  void rhs(double t, std::span<const double> x, std::span<double> xdot) override { plan_.rhs(t, x, xdot); }
  bool has_jacobian() const override { return true; }
  void jacobian(double t, std::span<const double> x, std::span<double> jac) override { plan_.jacobian(t, x, jac); }
  std::vector<std::string> state_names() const override { return plan_.state_names(); }
  double atol_scale(std::size_t index) const override { return plan_.atol_scale(index); }

  Drive drive() const override { return s_.drive; }
  ModelKind kind() const override { return ModelKind::bond_graph; }
  const RobotParams& params() const override { return s_.params; }
  void set_input(const Vec3& input) override {
    for (int w = 0; w < 3; ++w) plan_.set_input(s_.input[w], input[w]);
  }
  Vec3 input() const override { return {plan_.input(s_.input[0]), plan_.input(s_.input[1]), plan_.input(s_.input[2])}; }

  std::vector<double> initial_state(const Pose& pose) const override {
    std::vector<double> x = s_.initial;
    x[s_.x] = pose[0];
    x[s_.y] = pose[1];
    x[s_.theta] = pose[2];
    return x;
  }

  RobotMotion observe_motion(double t, std::span<const double> x) override {
    double flows[6];  // the motion probe's bonds: vx, vy, omega, then the three wheels
    plan_.evaluate_flows(*s_.motion, t, x, flows);
    RobotMotion m;
    m.pose = {x[s_.x], x[s_.y], x[s_.theta]};
    m.velocity = {flows[0], flows[1], flows[2]};
    m.wheel_speed_rad_s = {flows[3], flows[4], flows[5]};
    return m;
  }

  // The body's momenta are body-frame (1_vx, 1_vy with linear I:m_x, I:m_y, I:Iz): an external force
  // enters them as efforts on those junctions, rotated into the body frame.
  BodyMotion body_motion(std::span<const double> x) const override {
    const double th = x[s_.theta], c = std::cos(th), s = std::sin(th);
    const double vx = x[s_.p_x] / s_.params.m, vy = x[s_.p_y] / s_.params.m;
    return {{x[s_.x], x[s_.y], th}, c * vx - s * vy, s * vx + c * vy, x[s_.p_theta] / s_.params.Iz};
  }
  void add_body_wrench(std::span<const double> x, std::span<double> xdot, double force_X_N, double force_Y_N,
                       double torque_z_Nm) const override {
    const double th = x[s_.theta], c = std::cos(th), s = std::sin(th);
    xdot[s_.p_x] += c * force_X_N + s * force_Y_N;
    xdot[s_.p_y] += -s * force_X_N + c * force_Y_N;
    xdot[s_.p_theta] += torque_z_Nm;
  }
  Vec3 wheel_speeds(double t, std::span<const double> x) override {
    Vec3 w;
    plan_.evaluate_flows(*s_.wheels, t, x, w);
    return w;
  }

  RobotObservation observe(double t, std::span<const double> x) override {
    plan_.evaluate(t, x);
    RobotObservation o;
    o.pose = {x[s_.x], x[s_.y], x[s_.theta]};
    o.velocity = {plan_.flow(s_.vx_bond), plan_.flow(s_.vy_bond), plan_.flow(s_.w_bond)};
    for (int w = 0; w < 3; ++w) {
      o.wheel_speed_rad_s[w] = plan_.flow(s_.wheel_bond[w]);
      o.slip_m_s[w] = plan_.flow(s_.slip_bond[w]);
      o.current_A[w] = s_.drive == Drive::voltage ? plan_.flow(s_.current_bond[w]) : 0.0;
    }
    o.energy = {plan_.stored_energy(x), x[s_.supplied], x[s_.dissipated]};
    o.supplied_power_W = plan_.supplied_power();
    o.dissipated_power_W = plan_.dissipated_power();
    return o;
  }

 private:
  std::shared_ptr<const BondGraphRobotPlan> shared_;
  const BondGraphRobotPlan& s_;
  CompiledBondGraph plan_;
};

}  // namespace

BondGraph build_twomr_bond_graph(Drive drive, const RobotParams& params, WheelInertia wheel_inertia) {
  return assemble(drive, params, Pose{0, 0, 0}, wheel_inertia);
}

std::shared_ptr<const BondGraphRobotPlan> compile_bond_graph_robot(Drive drive, const RobotParams& params) {
  return std::make_shared<const BondGraphRobotPlan>(drive, params);
}

std::unique_ptr<RobotModel> make_bond_graph_robot(std::shared_ptr<const BondGraphRobotPlan> plan) {
  if (!plan) throw std::invalid_argument("make_bond_graph_robot: null plan");
  return std::make_unique<BondGraphRobot>(std::move(plan));
}

std::unique_ptr<RobotModel> make_bond_graph_robot(Drive drive, const RobotParams& params) {
  return make_bond_graph_robot(compile_bond_graph_robot(drive, params));
}

const BondGraphRobotPlan* shared_plan_of(const RobotModel& model) {
  const auto* robot = dynamic_cast<const BondGraphRobot*>(&model);
  return robot != nullptr ? robot->shared() : nullptr;
}

nlohmann::json describe_twomr_bond_graph(Drive drive, const RobotParams& params) {
  CompiledBondGraph plan(build_twomr_bond_graph(drive, params));
  nlohmann::json j = to_json(plan);
  j["drive"] = to_string(drive);
  j["operations"] = plan.operation_count();
  return j;
}

nlohmann::json describe_twomr_bond_graph(Drive drive, const RobotParams& params, WheelInertia wheel_inertia) {
  if (wheel_inertia == WheelInertia::folded) {
    nlohmann::json j = describe_twomr_bond_graph(drive, params);
    CompiledBondGraph plan(build_twomr_bond_graph(drive, params));
    j["wheel_inertia"] = "folded";
    j["report"] = to_json(plan.report());
    return j;
  }
  BondGraph drawn = build_twomr_bond_graph(drive, params, WheelInertia::separate);
  CompiledBondGraph plan(drawn);
  // The graph as drawn, not as compiled (where each eliminated inertia is a null source).
  nlohmann::json j = to_json(drawn, &plan.causality());
  j["states"] = to_json(plan).at("states");
  j["drive"] = to_string(drive);
  j["operations"] = plan.operation_count();
  j["wheel_inertia"] = "separate";
  j["report"] = to_json(plan.report());
  return j;
}

}  // namespace twomr::sim
