#pragma once
// The server-wide memory budget (--memory-budget-mb). Every simulation holds a Charge: the bytes
// it is estimated to need, from its robots and the samples it will have recorded. A request that
// would take the total past the budget (sim.create, scenario.run, sim.step, sim.run, and an
// open-ended run as it goes) is refused with -32006, data "memory_budget_mb", naming the flag.
#include <cstddef>
#include <mutex>
#include <string>

#include "twomr/protocol/errors.hpp"

namespace twomr::server {

// The estimate of docs/performance.md: a robot's model, integrator and state (and its firmware's
// state with the copies a roll-back keeps, one per sample of a chunk), plus the trajectory columns
// of every recorded sample (t, x, y, theta, vx, vy, omega, three wheel speeds and the odometry).
constexpr std::size_t kBytesPerRobot = 32'000;
constexpr std::size_t kBytesPerRecordedSample = 13 * sizeof(double);

std::size_t estimated_bytes(std::size_t robots, std::size_t recorded_samples);

class MemoryBudget {
 public:
  explicit MemoryBudget(std::size_t budget_mb);
  MemoryBudget(const MemoryBudget&) = delete;
  MemoryBudget& operator=(const MemoryBudget&) = delete;

  // Bytes held against the budget, given back when the Charge goes. Strand-only like its owner.
  class Charge {
   public:
    Charge() = default;
    Charge(Charge&& other) noexcept;
    Charge& operator=(Charge&& other) noexcept;
    ~Charge();
    std::size_t bytes() const { return bytes_; }
    // Holds `bytes` in all (never less than now). Throws the budget's RpcError, charge unchanged,
    // if the budget cannot give the difference; `what` says what needs it ("simulation sim-3").
    void grow_to(std::size_t bytes, const std::string& what);
    void release();

   private:
    friend class MemoryBudget;
    MemoryBudget* budget_ = nullptr;
    std::size_t bytes_ = 0;
  };

  // A charge of `bytes`, or throws the budget's RpcError.
  Charge charge(std::size_t bytes, const std::string& what);
  std::size_t budget_bytes() const { return budget_bytes_; }
  std::size_t used_bytes() const;

 private:
  bool take(std::size_t bytes);
  void give_back(std::size_t bytes);
  protocol::RpcError refusal(std::size_t more_bytes, std::size_t total_bytes, const std::string& what) const;

  const std::size_t budget_mb_;
  const std::size_t budget_bytes_;
  mutable std::mutex mutex_;
  std::size_t used_ = 0;
};

}  // namespace twomr::server
