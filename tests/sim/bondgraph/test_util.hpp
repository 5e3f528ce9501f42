#pragma once
// What the bond-graph suites share: the tight solver their tolerances are derived for, and the
// global error bound those tolerances give.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "twomr/ode/integrator.hpp"

namespace twomr::sim::test {

inline SolverOptions TightSolver() {
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  return options;
}

// Global error bound after `steps` steps for a state whose amplitude over the run is `scale`, with
// the absolute tolerance scaled as the system (an OdeSystem or a DaeSystem) asks for that state.
template <class System>
double Bound(const SolverOptions& options, const System& system, std::size_t index, double scale,
             std::int64_t steps) {
  return static_cast<double>(std::max<std::int64_t>(steps, 1)) *
         (options.rtol * scale + options.atol * system.atol_scale(index));
}

}  // namespace twomr::sim::test
