#pragma once
// One robot's recorded samples: all of them, or only the latest `window` (older ones dropped), so
// that a simulation can run for days in bounded memory. The columns are a ring once the window is
// full: dropping the oldest sample moves an index and never shifts the others, so recording costs
// the same whatever the window's size. The ring has room for one chunk of samples beyond the
// window: a chunk records into it and trim() drops what is past the window only at the chunk's
// end, so a roll-back to a sample inside the chunk never needs a sample already dropped, and what
// is held after each chunk (the latest `window` samples) does not depend on how a run was cut.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "twomr/robot/robot.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {

class SampleWindow {
 public:
  static constexpr std::size_t kUnbounded = std::numeric_limits<std::size_t>::max();

  // Samples held (the oldest first), and the samples ever recorded (held or dropped).
  std::size_t size() const { return size_; }
  std::uint64_t recorded() const { return dropped_ + size_; }
  std::size_t window() const { return window_; }
  // The most samples held at any moment: the window and one chunk in flight.
  std::size_t capacity() const { return window_ == kUnbounded ? kUnbounded : window_ + slack_; }

  // From now on keep the latest `window` samples (>= 1) after each trim(); `slack` is the most
  // samples one chunk records before its trim(). Drops the oldest beyond the window now.
  void set_window(std::size_t window, std::size_t slack);
  void push(double t_s, const RobotMotion& motion, const Pose& odometry);
  // Keeps the samples recorded before the `recorded`-th (a roll-back); recorded >= what the last
  // trim() left dropped, which a chunk's roll-back always is.
  void truncate_to_recorded(std::uint64_t recorded);
  // Drops the oldest samples beyond the window.
  void trim();

  double t_at(std::size_t i) const { return columns_[0][slot(i)]; }  // i-th held sample's time
  // The held samples with t >= t_min_s, every stride-th of them, as a Trajectory named `id`.
  Trajectory extract(const std::string& id, double t_min_s, std::size_t stride) const;
  // Every held sample as a Trajectory named `id`, leaving the window empty (as
  // truncate_to_recorded of the samples dropped so far leaves it). Plain columns are a
  // Trajectory's, so they are moved out, not copied: a scenario result then holds the only copy of
  // its samples, and its end costs no second set of them (docs/performance.md, "Large results").
  Trajectory take(const std::string& id);

 private:
  // t, x, y, theta, vx, vy, omega, the three wheel speeds and the odometry's x, y, theta, as in
  // Trajectory.
  static constexpr std::size_t kColumns = 13;
  std::size_t slot(std::size_t i) const {
    const std::size_t s = head_ + i;
    return s < slots_ ? s : s - slots_;
  }
  // Makes the columns a ring of capacity() slots (the held samples first, in order).
  void make_ring();
  // A trajectory's columns in the order of columns_.
  static std::array<std::vector<double>*, kColumns> columns_of(Trajectory& trajectory);

  std::array<std::vector<double>, kColumns> columns_;
  std::size_t window_ = kUnbounded;
  std::size_t slack_ = 0;
  bool ring_ = false;       // columns_ are capacity() slots used as a ring from head_
  std::size_t slots_ = 0;   // the ring's slots (ring_ only)
  std::size_t head_ = 0;    // slot of the oldest held sample (ring_ only; 0 otherwise)
  std::size_t size_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace twomr::sim
