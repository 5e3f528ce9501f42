#pragma once
// The contract between a model and the integrator: x' = f(t, x) with the model's inputs held
// constant between calls to the model's own input setters (piecewise-constant inputs).
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace twomr::sim {

class OdeSystem {
 public:
  virtual ~OdeSystem() = default;

  virtual std::size_t state_size() const = 0;
  // x and xdot have state_size() entries; must not allocate (called inside CVODE's loop).
  virtual void rhs(double t, std::span<const double> x, std::span<double> xdot) = 0;
  // Dense Jacobian df/dx, column-major, state_size()^2 entries. Only called when has_jacobian().
  virtual bool has_jacobian() const { return false; }
  virtual void jacobian(double /*t*/, std::span<const double> /*x*/, std::span<double> /*jac*/) {}
  // Names of the states, for error messages and accessors (state_size() entries).
  virtual std::vector<std::string> state_names() const = 0;
  // Absolute-tolerance scale per state (1 = use atol as given); lets energy states, whose magnitude
  // grows with the run, share one atol with the dynamics.
  virtual double atol_scale(std::size_t /*index*/) const { return 1.0; }
};

}  // namespace twomr::sim
