// make_robot_model: the one place that turns (kind, drive, params) into a running model.
//
// Bond-graph robots with the same drive and parameter values share one immutable compiled plan
// (BondGraphRobotPlan): the cache below maps (kind, drive, the parameters' bit patterns) to the
// plan that robots alive use, by weak references, pruned as the map grows. It also keeps the
// kRetainedPlans plans made or reused last alive after their last robot has gone: a batch of
// scenarios creates and destroys simulations of the same robot one after another, and compiling the
// plan each time would cost a large share of a short run (docs/performance.md, "Why the cold start is not the comparison").
#include <algorithm>
#include <bit>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

#include "newton_euler.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

namespace twomr::sim {
namespace {

// Exact parameter values: bit patterns, so that only identical doubles (not merely equal ones,
// such as 0.0 and -0.0) share a plan.
using PlanKey = std::tuple<int, int, std::vector<std::uint64_t>>;

PlanKey plan_key(ModelKind kind, Drive drive, const RobotParams& params) {
  std::vector<std::uint64_t> bits;
  bits.reserve(RobotParams::names().size());
  for (const std::string& name : RobotParams::names()) bits.push_back(std::bit_cast<std::uint64_t>(params.get(name)));
  return {static_cast<int>(kind), static_cast<int>(drive), std::move(bits)};
}

// Few enough that the retained plans' memory stays small beside one simulation's (a plan's size is
// in docs/performance.md).
constexpr std::size_t kRetainedPlans = 8;

class PlanCache {
 public:
  std::shared_ptr<const BondGraphRobotPlan> bond_graph(Drive drive, const RobotParams& params) {
    const PlanKey key = plan_key(ModelKind::bond_graph, drive, params);
    {
      std::lock_guard lock(mutex_);
      if (auto it = entries_.find(key); it != entries_.end()) {
        if (auto plan = it->second.lock()) {
          retain(plan);
          return plan;
        }
      }
    }
    // Compiled outside the lock, so that simulations created on other threads do not wait for
    // it; if another thread compiled the same plan meanwhile, its plan is the one shared.
    std::shared_ptr<const BondGraphRobotPlan> compiled = compile_bond_graph_robot(drive, params);
    std::lock_guard lock(mutex_);
    std::weak_ptr<const BondGraphRobotPlan>& entry = entries_[key];
    if (auto existing = entry.lock()) {
      retain(existing);
      return existing;
    }
    entry = compiled;
    retain(compiled);
    if (entries_.size() >= prune_at_) {
      std::erase_if(entries_, [](const auto& e) { return e.second.expired(); });
      prune_at_ = 2 * entries_.size() + 16;
    }
    return compiled;
  }

  // Plans that a robot runs: beyond the cache's own reference if it retains the plan.
  std::size_t live() {
    std::lock_guard lock(mutex_);
    std::size_t n = 0;
    for (const auto& e : entries_) {
      const auto plan = e.second.lock();
      if (!plan) continue;
      const bool retained = std::find(retained_.begin(), retained_.end(), plan) != retained_.end();
      n += plan.use_count() > 1 + (retained ? 1 : 0) ? 1 : 0;  // 1: `plan` itself
    }
    return n;
  }

  std::size_t retained() {
    std::lock_guard lock(mutex_);
    return retained_.size();
  }

  void release_retained() {
    std::vector<std::shared_ptr<const BondGraphRobotPlan>> released;
    {
      std::lock_guard lock(mutex_);
      released.swap(retained_);
    }
    // The plans are destroyed here, outside the lock.
  }

 private:
  // Moves `plan` to the front of the retained plans (most recent first), dropping the oldest.
  // Called with mutex_ held; the plan dropped, if it was the last reference, is destroyed under the
  // lock, which is rare (only when a ninth distinct plan is made) and cheap next to compiling one.
  void retain(const std::shared_ptr<const BondGraphRobotPlan>& plan) {
    auto it = std::find(retained_.begin(), retained_.end(), plan);
    if (it == retained_.end()) {
      if (retained_.size() == kRetainedPlans) retained_.pop_back();
      retained_.insert(retained_.begin(), plan);
    } else {
      std::rotate(retained_.begin(), it, it + 1);
    }
  }

  std::mutex mutex_;
  std::vector<std::shared_ptr<const BondGraphRobotPlan>> retained_;
  std::map<PlanKey, std::weak_ptr<const BondGraphRobotPlan>> entries_;
  std::size_t prune_at_ = 16;
};

// Never destroyed, so that robots may be created and destroyed during static destruction too.
PlanCache& plan_cache() {
  static PlanCache* cache = new PlanCache;
  return *cache;
}

}  // namespace

std::unique_ptr<RobotModel> make_robot_model(ModelKind kind, Drive drive, const RobotParams& params) {
  return make_robot_model(kind, drive, ValidRobotParams::check(params));
}

std::unique_ptr<RobotModel> make_robot_model(ModelKind kind, Drive drive, const ValidRobotParams& valid) {
  const RobotParams& params = valid;
  switch (kind) {
    case ModelKind::newton_euler:
      return make_newton_euler_robot(drive, params);
    case ModelKind::bond_graph:
      return make_bond_graph_robot(plan_cache().bond_graph(drive, params));
  }
  throw std::invalid_argument("make_robot_model: unknown model kind");
}

std::size_t shared_model_count() { return plan_cache().live(); }
std::size_t retained_model_count() { return plan_cache().retained(); }
void release_retained_models() { plan_cache().release_retained(); }

}  // namespace twomr::sim
