#pragma once
// The closed form both contact suites check the Hunt-Crossley law against (docs/model.md,
// "Contact between bodies", Restitution): in a free head-on impact m_eff x'' = -k x^n (1 + c x'),
// dividing by (1 + c x') and integrating over the contact gives g(v_out) = g(v_in) with
// g(v) = v - ln(1 + c v)/c, whatever m_eff, k and n.
#include <cmath>

namespace twomr::sim::test {

// The coefficient of restitution e = -v_out/v_in for damping c (s/m) and approach speed v_in
// (m/s, > 0): the root of g on (-1/c, 0), by bisection to the last bit.
inline double RestitutionClosedForm(double c, double v_in) {
  auto g = [&](double v) { return v - std::log1p(c * v) / c; };
  const double target = g(v_in);
  double lo = -1 / c * (1 - 1e-15), hi = 0;  // g decreases from +inf to 0 on (-1/c, 0)
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (g(mid) > target ? lo : hi) = mid;
  }
  return -0.5 * (lo + hi) / v_in;
}

}  // namespace twomr::sim::test
