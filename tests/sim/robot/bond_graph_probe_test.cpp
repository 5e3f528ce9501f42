// Flow probes: a slice of the plan that computes a few flows must give exactly (bit for bit) the
// flows evaluate() gives, on every bond of a graph with every element kind and on the TWOMR robot
// whose trajectory samples use one.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <vector>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/robot/robot.hpp"

namespace twomr::sim {
namespace {

BondGraph load_all_kinds() {
  const std::string path = std::string(TWOMR_SOURCE_DIR) + "/tests/sim/bondgraph/data/bond_graph_all_kinds.json";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return bond_graph_from_json(nlohmann::json::parse(in));
}

// Deterministic states spread over signs and magnitudes, zero and -0 included.
std::vector<std::vector<double>> test_states(std::size_t n) {
  std::vector<std::vector<double>> states{std::vector<double>(n, 0.0), std::vector<double>(n, -0.0)};
  std::uint64_t seed = 7;
  for (int k = 0; k < 40; ++k) {
    std::vector<double> x(n);
    for (double& v : x) {
      seed = seed * 6364136223846793005ull + 1442695040888963407ull;
      const double u = static_cast<double>(seed >> 11) / static_cast<double>(1ull << 53);
      v = (u - 0.5) * std::pow(10.0, static_cast<double>(k % 7) - 3.0);
    }
    states.push_back(std::move(x));
  }
  return states;
}

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

TEST(FlowProbe, EveryBondAloneMatchesEvaluateBitForBit) {
  CompiledBondGraph reference(load_all_kinds());
  CompiledBondGraph probed(reference.plan());
  const std::size_t bonds = reference.graph().bonds().size();
  ASSERT_GT(bonds, 10u);
  for (std::size_t b = 0; b < bonds; ++b) {
    const std::size_t wanted[] = {b};
    const auto probe = probed.flow_probe(wanted);
    EXPECT_LE(CompiledBondGraph::operation_count(*probe), reference.operation_count());
    for (const auto& x : test_states(reference.state_size())) {
      reference.evaluate(0.3, x);
      probed.evaluate_flows(*probe, 0.3, x);
      ASSERT_TRUE(same_bits(probed.flow(b), reference.flow(b)))
          << "bond " << b << ": " << probed.flow(b) << " vs " << reference.flow(b);
    }
  }
}

// The overload that writes the flows out gives them in the order the probe was asked for them.
TEST(FlowProbe, FlowsWrittenOutAreThoseOfEvaluateInTheOrderAsked) {
  CompiledBondGraph reference(load_all_kinds());
  CompiledBondGraph probed(reference.plan());
  const std::size_t bonds = reference.graph().bonds().size();
  const std::vector<std::size_t> wanted = {bonds - 1, 0, bonds / 2};
  const auto probe = probed.flow_probe(wanted);
  for (const auto& x : test_states(reference.state_size())) {
    reference.evaluate(0.3, x);
    double flows[3];
    probed.evaluate_flows(*probe, 0.3, x, flows);
    for (std::size_t k = 0; k < wanted.size(); ++k) {
      ASSERT_TRUE(same_bits(flows[k], reference.flow(wanted[k]))) << "bond " << wanted[k];
    }
  }
  double too_few[2];
  EXPECT_THROW(probed.evaluate_flows(*probe, 0.3, test_states(reference.state_size())[2], too_few),
               std::invalid_argument);
}

TEST(FlowProbe, ABelongsToItsPlanOnly) {
  CompiledBondGraph a(load_all_kinds());
  CompiledBondGraph b(load_all_kinds());  // the same graph, another plan
  const std::size_t wanted[] = {0};
  const auto probe = a.flow_probe(wanted);
  const std::vector<double> x(b.state_size(), 0.1);
  EXPECT_THROW(b.evaluate_flows(*probe, 0.0, x), std::invalid_argument);
  EXPECT_THROW(a.flow_probe(std::vector<std::size_t>{a.graph().bonds().size()}), std::out_of_range);
}

class RobotMotionProbe : public ::testing::TestWithParam<Drive> {};
INSTANTIATE_TEST_SUITE_P(Drives, RobotMotionProbe, ::testing::Values(Drive::torque, Drive::voltage),
                         [](const auto& info) { return to_string(info.param); });

TEST_P(RobotMotionProbe, MotionIsTheObservationsMotionBitForBit) {
  for (ModelKind kind : {ModelKind::bond_graph, ModelKind::newton_euler}) {
    auto model = make_robot_model(kind, GetParam(), preset("paper"));
    model->set_input({0.3, -1.2, 0.7});
    for (const auto& x : test_states(model->state_size())) {
      const RobotObservation o = model->observe(0.5, x);
      const RobotMotion m = model->observe_motion(0.5, x);
      for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_TRUE(same_bits(m.pose[k], o.pose[k])) << to_string(kind);
        ASSERT_TRUE(same_bits(m.velocity[k], o.velocity[k])) << to_string(kind) << " velocity " << k;
        ASSERT_TRUE(same_bits(m.wheel_speed_rad_s[k], o.wheel_speed_rad_s[k])) << to_string(kind) << " wheel " << k;
      }
    }
  }
}

// The controller's tick reads only the wheel speeds (every robot's odometry, every tick): the same
// bits as the whole observation's.
TEST_P(RobotMotionProbe, WheelSpeedsAreTheObservationsBitForBit) {
  for (ModelKind kind : {ModelKind::bond_graph, ModelKind::newton_euler}) {
    auto model = make_robot_model(kind, GetParam(), preset("paper"));
    model->set_input({0.3, -1.2, 0.7});
    for (const auto& x : test_states(model->state_size())) {
      const RobotObservation o = model->observe(0.5, x);
      const Vec3 w = model->wheel_speeds(0.5, x);
      for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_TRUE(same_bits(w[k], o.wheel_speed_rad_s[k])) << to_string(kind) << " wheel " << k;
      }
    }
  }
}

}  // namespace
}  // namespace twomr::sim
