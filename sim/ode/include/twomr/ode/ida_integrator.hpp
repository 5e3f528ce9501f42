#pragma once
// IDA (SUNDIALS 6.4) integration of a DaeSystem: variable-order BDF, Newton iteration, dense direct
// solver. Consistent initial conditions come from IDACalcIC: the differential components of y0 are
// kept, the algebraic ones and every derivative solved for. One RAII owner holds context, vectors,
// matrix, linear solver and IDA memory, released in reverse order of creation. Every IDA failure is
// a SolverError carrying IDA's flag name and message and the time reached; after a failure the
// integrator is back at its last good (t, y, y') and can be used again.
#include <memory>
#include <span>

#include "twomr/ode/dae_system.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim {

class IdaIntegrator {
 public:
  // yp0 is the first guess of y' (and y0's algebraic components the guess of those); first_output_s
  // (> t0_s) is the time IDACalcIC sizes its trial step by. options.analytic_jacobian chooses the
  // system's Jacobian (when it has one) over IDA's difference quotients. Throws SolverError when no
  // consistent initial condition is found.
  IdaIntegrator(DaeSystem& system, double t0_s, std::span<const double> y0, std::span<const double> yp0,
                const SolverOptions& options, double first_output_s);
  ~IdaIntegrator();
  IdaIntegrator(const IdaIntegrator&) = delete;
  IdaIntegrator& operator=(const IdaIntegrator&) = delete;

  // Integrates to exactly t_out_s (a stop time is set). Throws SolverError; on failure t(), y() and
  // yp() are those before the call.
  void advance_to(double t_out_s);
  // Dense output, as Integrator::interpolate_to: IDA steps on (one step per IDASolve call) until
  // its own time reaches t_out_s, never past stop_s >= t_out_s, which it lands on exactly, and
  // y(t_out_s), y'(t_out_s) come from its interpolating polynomial (IDAGetDky). The steps depend
  // only on restarts and stops, not on where outputs are taken. first_output_s (> t()) is the time
  // IDA sizes its first step by after a (re)start. At most options.max_num_steps steps per call.
  // Throws SolverError as advance_to does.
  void interpolate_to(double t_out_s, double stop_s, double first_output_s);
  // Restart at the current time from y's differential components (after an input discontinuity):
  // the algebraic components and the derivatives are made consistent again.
  void reinit(double first_output_s);

  double t() const;
  std::span<const double> y() const;
  std::span<const double> yp() const;
  IntegratorStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace twomr::sim
