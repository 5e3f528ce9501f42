#include "memory_budget.hpp"

#include <limits>

namespace twomr::server {

namespace {
constexpr std::size_t kMiB = std::size_t{1} << 20;

std::size_t saturating_mul(std::size_t a, std::size_t b) {
  if (a != 0 && b > std::numeric_limits<std::size_t>::max() / a) return std::numeric_limits<std::size_t>::max();
  return a * b;
}

std::size_t saturating_add(std::size_t a, std::size_t b) {
  return b > std::numeric_limits<std::size_t>::max() - a ? std::numeric_limits<std::size_t>::max() : a + b;
}

std::string megabytes(std::size_t bytes) { return std::to_string(bytes / kMiB + (bytes % kMiB ? 1 : 0)) + " MB"; }
}  // namespace

std::size_t estimated_bytes(std::size_t robots, std::size_t recorded_samples) {
  return saturating_mul(robots, saturating_add(kBytesPerRobot, saturating_mul(recorded_samples, kBytesPerRecordedSample)));
}

MemoryBudget::MemoryBudget(std::size_t budget_mb) : budget_mb_(budget_mb), budget_bytes_(saturating_mul(budget_mb, kMiB)) {}

std::size_t MemoryBudget::used_bytes() const {
  std::lock_guard lock(mutex_);
  return used_;
}

bool MemoryBudget::take(std::size_t bytes) {
  std::lock_guard lock(mutex_);
  if (bytes > budget_bytes_ - used_) return false;
  used_ += bytes;
  return true;
}

void MemoryBudget::give_back(std::size_t bytes) {
  std::lock_guard lock(mutex_);
  used_ -= bytes;
}

protocol::RpcError MemoryBudget::refusal(std::size_t more_bytes, std::size_t total_bytes, const std::string& what) const {
  const std::size_t used = used_bytes();
  return protocol::limit_exceeded(
      "memory_budget_mb", what + " would need about " + megabytes(total_bytes) + " (" + megabytes(more_bytes) +
                              " more), past the server's memory budget of " + std::to_string(budget_mb_) + " MB (" +
                              megabytes(used) + " in use): destroy simulations, or start twomr-server with a larger "
                              "--memory-budget-mb");
}

MemoryBudget::Charge MemoryBudget::charge(std::size_t bytes, const std::string& what) {
  if (!take(bytes)) throw refusal(bytes, bytes, what);
  Charge out;
  out.budget_ = this;
  out.bytes_ = bytes;
  return out;
}

MemoryBudget::Charge::Charge(Charge&& other) noexcept : budget_(other.budget_), bytes_(other.bytes_) {
  other.budget_ = nullptr;
  other.bytes_ = 0;
}

MemoryBudget::Charge& MemoryBudget::Charge::operator=(Charge&& other) noexcept {
  if (this != &other) {
    release();
    budget_ = other.budget_;
    bytes_ = other.bytes_;
    other.budget_ = nullptr;
    other.bytes_ = 0;
  }
  return *this;
}

MemoryBudget::Charge::~Charge() { release(); }

void MemoryBudget::Charge::release() {
  if (budget_ && bytes_ > 0) budget_->give_back(bytes_);
  budget_ = nullptr;
  bytes_ = 0;
}

void MemoryBudget::Charge::grow_to(std::size_t bytes, const std::string& what) {
  if (bytes <= bytes_ || !budget_) return;
  if (!budget_->take(bytes - bytes_)) throw budget_->refusal(bytes - bytes_, bytes, what);
  bytes_ = bytes;
}

}  // namespace twomr::server
