#pragma once
// The contract between a model and the DAE integrator: F(t, y, y') = 0, fully implicit, of index 1
// (the Jacobian dF/dy + cj dF/dy' is non-singular for the step sizes taken), with the model's inputs
// held constant between calls to its own input setters, as for an OdeSystem.
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace twomr::sim {

class DaeSystem {
 public:
  virtual ~DaeSystem() = default;

  virtual std::size_t state_size() const = 0;
  // Per component: true where its derivative appears in F (a differential variable), false for an
  // algebraic one. The consistent initial conditions keep the differential components as given.
  virtual std::vector<bool> differential() const = 0;
  // y, yp and r have state_size() entries; must not allocate (called inside IDA's loop).
  virtual void residual(double t, std::span<const double> y, std::span<const double> yp, std::span<double> r) = 0;
  // Dense dF/dy + cj dF/dy', column-major, state_size()^2 entries. Only called when has_jacobian().
  virtual bool has_jacobian() const { return false; }
  virtual void jacobian(double /*t*/, double /*cj*/, std::span<const double> /*y*/, std::span<const double> /*yp*/,
                        std::span<double> /*jac*/) {}
  virtual std::vector<std::string> state_names() const = 0;
  // Absolute-tolerance scale per component, as OdeSystem::atol_scale.
  virtual double atol_scale(std::size_t /*index*/) const { return 1.0; }
};

}  // namespace twomr::sim
