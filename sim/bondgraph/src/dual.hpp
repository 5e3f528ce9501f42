#pragma once
// Forward-mode dual numbers, for the Jacobian (one column per pass through a plan), and the
// functions a signal applies, on doubles and on duals.
#include <cmath>
#include <type_traits>

#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim::plan {

// Value and derivative along one direction.
struct Dual {
  double v = 0;
  double d = 0;
};
inline Dual operator+(Dual a, Dual b) { return {a.v + b.v, a.d + b.d}; }
inline Dual operator*(Dual a, Dual b) { return {a.v * b.v, a.d * b.v + a.v * b.d}; }
inline Dual operator*(double c, Dual a) { return {c * a.v, c * a.d}; }
inline Dual operator/(Dual a, Dual b) { return {a.v / b.v, (a.d * b.v - a.v * b.d) / (b.v * b.v)}; }
inline double value_of(double a) { return a; }
inline double value_of(Dual a) { return a.v; }

template <class T>
T apply_function(Signal::Function f, T x) {
  if constexpr (std::is_same_v<T, double>) {
    switch (f) {
      case Signal::Function::linear: return x;
      case Signal::Function::sin: return std::sin(x);
      case Signal::Function::cos: return std::cos(x);
    }
    return x;
  } else {
    switch (f) {
      case Signal::Function::linear: return x;
      case Signal::Function::sin: return {std::sin(x.v), std::cos(x.v) * x.d};
      case Signal::Function::cos: return {std::cos(x.v), -std::sin(x.v) * x.d};
    }
    return x;
  }
}

}  // namespace twomr::sim::plan
