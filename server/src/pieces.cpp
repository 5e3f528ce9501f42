#include "pieces.hpp"

#include <algorithm>
#include <cmath>

namespace twomr::server {

PieceSizer::PieceSizer(std::chrono::milliseconds work_slice)
    : budget_s_(0.25 * std::chrono::duration<double>(work_slice).count()) {}

int PieceSizer::samples(bool subscribed) const {
  if (subscribed || !(sample_wall_s_ > 0)) return 1;
  const double fit = std::floor(budget_s_ / sample_wall_s_);
  return fit >= kMaxPieceSamples ? kMaxPieceSamples : std::max(1, static_cast<int>(fit));
}

double piece_end(const sim::Simulation& simulation, int samples) {
  double end = simulation.t();
  for (int k = 0; k < samples; ++k) end = simulation.next_sample_time(end);
  return end;
}

}  // namespace twomr::server
