#include "sample_window.hpp"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace twomr::sim {

void SampleWindow::make_ring() {
  const std::size_t slots = capacity();
  for (auto& column : columns_) {
    std::vector<double> ring(slots);
    for (std::size_t i = 0; i < size_; ++i) ring[i] = column[slot(i)];
    column = std::move(ring);
  }
  ring_ = true;
  slots_ = slots;
  head_ = 0;
}

void SampleWindow::set_window(std::size_t window, std::size_t slack) {
  window = std::max<std::size_t>(window, 1);
  if (window == kUnbounded) {
    if (ring_) {  // back to plain columns, the held samples in order
      for (auto& column : columns_) {
        std::vector<double> plain(size_);
        for (std::size_t i = 0; i < size_; ++i) plain[i] = column[slot(i)];
        column = std::move(plain);
      }
      ring_ = false;
      slots_ = 0;
      head_ = 0;
    }
    window_ = window;
    slack_ = 0;
    return;
  }
  if (size_ > window) {  // a smaller window: the oldest go now, once
    const std::size_t drop = size_ - window;
    if (ring_) {
      head_ = slot(drop);
    } else {
      for (auto& column : columns_) column.erase(column.begin(), column.begin() + static_cast<std::ptrdiff_t>(drop));
    }
    size_ = window;
    dropped_ += drop;
  }
  window_ = window;
  slack_ = slack;
  if (ring_) make_ring();  // the ring's room follows the window (and gives back what it no longer needs)
}

void SampleWindow::push(double t_s, const RobotMotion& motion, const Pose& odometry) {
  const double values[kColumns] = {t_s,
                                   motion.pose[0],
                                   motion.pose[1],
                                   motion.pose[2],
                                   motion.velocity[0],
                                   motion.velocity[1],
                                   motion.velocity[2],
                                   motion.wheel_speed_rad_s[0],
                                   motion.wheel_speed_rad_s[1],
                                   motion.wheel_speed_rad_s[2],
                                   odometry[0],
                                   odometry[1],
                                   odometry[2]};
  if (!ring_ && window_ != kUnbounded) {
    if (size_ >= window_) {
      make_ring();
    } else if (columns_[0].size() == columns_[0].capacity()) {
      // Growing towards the window: never reserve past it (the ring takes over from there).
      const std::size_t room = std::min(window_, std::max<std::size_t>(64, 2 * columns_[0].capacity()));
      for (auto& column : columns_) column.reserve(room);
    }
  }
  if (!ring_) {
    for (std::size_t c = 0; c < kColumns; ++c) columns_[c].push_back(values[c]);
  } else {
    if (size_ == slots_) throw std::logic_error("SampleWindow: more samples in one chunk than its slack");
    const std::size_t s = slot(size_);
    for (std::size_t c = 0; c < kColumns; ++c) columns_[c][s] = values[c];
  }
  ++size_;
}

void SampleWindow::truncate_to_recorded(std::uint64_t recorded) {
  if (recorded < dropped_) throw std::logic_error("SampleWindow: roll-back to a sample already dropped");
  const auto keep = static_cast<std::size_t>(recorded - dropped_);
  if (keep >= size_) return;
  size_ = keep;
  if (!ring_) {
    for (auto& column : columns_) column.resize(keep);
  }
}

void SampleWindow::trim() {
  if (size_ <= window_) return;  // always so for plain columns: push() makes the ring first
  const std::size_t drop = size_ - window_;
  head_ = slot(drop);
  size_ = window_;
  dropped_ += drop;
}

Trajectory SampleWindow::extract(const std::string& id, double t_min_s, std::size_t stride) const {
  // The first held sample at or after t_min_s (times increase along the window).
  std::size_t lo = 0;
  std::size_t hi = size_;
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (t_at(mid) < t_min_s) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  Trajectory out;
  out.id = id;
  const auto outputs = columns_of(out);
  const std::size_t count = lo < size_ ? (size_ - lo + stride - 1) / stride : 0;
  for (std::size_t c = 0; c < kColumns; ++c) {
    std::vector<double>& to = *outputs[c];
    const std::vector<double>& from = columns_[c];
    to.reserve(count);
    for (std::size_t i = lo; i < size_; i += stride) to.push_back(from[slot(i)]);
  }
  return out;
}

Trajectory SampleWindow::take(const std::string& id) {
  if (ring_) {
    Trajectory out = extract(id, -std::numeric_limits<double>::infinity(), 1);
    truncate_to_recorded(dropped_);
    return out;
  }
  Trajectory out;
  out.id = id;
  const auto outputs = columns_of(out);
  for (std::size_t c = 0; c < kColumns; ++c) {
    *outputs[c] = std::move(columns_[c]);
    columns_[c] = std::vector<double>();
  }
  size_ = 0;
  return out;
}

std::array<std::vector<double>*, SampleWindow::kColumns> SampleWindow::columns_of(Trajectory& trajectory) {
  return {&trajectory.t_s,
          &trajectory.x_m,
          &trajectory.y_m,
          &trajectory.theta_rad,
          &trajectory.vx_m_s,
          &trajectory.vy_m_s,
          &trajectory.omega_rad_s,
          &trajectory.wheel_speed_rad_s[0],
          &trajectory.wheel_speed_rad_s[1],
          &trajectory.wheel_speed_rad_s[2],
          &trajectory.odometry_x_m,
          &trajectory.odometry_y_m,
          &trajectory.odometry_theta_rad};
}

}  // namespace twomr::sim
