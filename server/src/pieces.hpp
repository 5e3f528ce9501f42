#pragma once
// The size of a piece: how many sample intervals one Simulation::advance_to call takes. Each call
// ends in a pass over every robot and a barrier, so taking several samples per call, when they fit
// in a quarter of a work slice, is much faster for large swarms (docs/performance.md, section 3,
// "Many robots"). Results do not depend on where a run is cut, so piece sizes change no number.
// The sizes follow the time integration takes (measured on steady_clock: CPU work, not pacing).
#include <chrono>

#include "twomr/scenario/simulation.hpp"

namespace twomr::server {

constexpr int kMaxPieceSamples = 32;

class PieceSizer {
 public:
  explicit PieceSizer(std::chrono::milliseconds work_slice);
  // As many samples as last took a quarter of a work slice, at most kMaxPieceSamples; one before
  // anything was measured, and while a subscription may need every sample.
  int samples(bool subscribed) const;
  // The last piece took wall_s for `samples` samples. A piece cut short by its limit counts as a
  // whole one: an estimate on the high side only makes the next piece smaller.
  void measured(double wall_s, int samples) { sample_wall_s_ = wall_s / samples; }

 private:
  double budget_s_;
  double sample_wall_s_ = 0;  // wall time per sample of the last piece (0: none measured yet)
};

// The sample `samples` intervals after the simulation's time.
double piece_end(const sim::Simulation& simulation, int samples);

}  // namespace twomr::server
