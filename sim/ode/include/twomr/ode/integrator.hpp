#pragma once
// CVODE (SUNDIALS 6.4) integration of an OdeSystem: BDF, Newton iteration, dense direct solver.
// One RAII owner holds context, vector, matrix, linear solver and CVODE memory, released in reverse
// order of creation. Every CVODE failure is a SolverError carrying CVODE's own message and the time
// reached; after a failure the integrator is back at its last good (t, x) and can be used again.
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "twomr/ode/ode_system.hpp"

namespace twomr::sim {

struct SolverOptions {
  double rtol = 1e-6;         // relative tolerance (-)
  double atol = 1e-9;         // absolute tolerance, in each state's own unit
  double max_step_s = 0.0;    // largest internal step (s); 0 = unlimited
  // Internal steps allowed per Integrator::advance_to call, and between two resets of the budget
  // for interpolate_to (Simulation resets it at every sample and restart: per sample interval).
  long max_num_steps = 500000;
  bool analytic_jacobian = true;  // false: CVODE's difference-quotient Jacobian
};

// SolverOptions that passed check(): rtol and atol finite and > 0, max_step finite and >= 0,
// max_num_steps > 0. check() is the only way to make one, so an Integrator given one has nothing
// left to reject. Errors name the option as above ("rtol", "max_step"); whoever read the options
// from somewhere names where (InputError::within("solver")).
class ValidSolverOptions {
 public:
  ValidSolverOptions() = default;  // the defaults are valid
  static ValidSolverOptions check(const SolverOptions& options);
  const SolverOptions& get() const { return options_; }
  operator const SolverOptions&() const { return options_; }
  const SolverOptions* operator->() const { return &options_; }

 private:
  explicit ValidSolverOptions(const SolverOptions& options) : options_(options) {}
  SolverOptions options_;
};

class SolverError : public std::runtime_error {
 public:
  SolverError(const std::string& what, double t_reached_s, int cvode_flag)
      : std::runtime_error(what), t_reached_s_(t_reached_s), cvode_flag_(cvode_flag) {}
  double t_reached_s() const { return t_reached_s_; }
  int cvode_flag() const { return cvode_flag_; }

 private:
  double t_reached_s_;
  int cvode_flag_;
};

namespace kernels {
struct FixedSizeKernels;  // cvode_kernels.hpp
}

// The state sizes an Integrator runs CVODE kernels of a fixed length for (unrolled loops): a
// registry made by fixed_size_cvode_kernels<N...>() (cvode_kernels.hpp, through the CMake target
// twomr_ode_fixed_size_kernels) by the layer that knows its models' sizes. Every other size, and
// every size with the empty registry, runs SUNDIALS' stock serial vector, dense matrix and dense
// linear solver.
class CvodeKernels {
 public:
  CvodeKernels() = default;
  // Throws invalid_argument if two kernels are for the same size.
  explicit CvodeKernels(std::vector<const kernels::FixedSizeKernels*> sizes);
  // The kernels for state_size, or null.
  const kernels::FixedSizeKernels* for_size(std::size_t state_size) const;

 private:
  std::vector<const kernels::FixedSizeKernels*> sizes_;
};

struct IntegratorStats {
  std::int64_t steps = 0;
  std::int64_t rhs_evals = 0;        // including those for difference-quotient Jacobians
  std::int64_t jacobian_evals = 0;
  std::int64_t nonlinear_iters = 0;
  std::int64_t error_test_fails = 0;
  std::int64_t reinits = 0;
};

// How an Integrator evaluates CVODE's interpolating polynomial at an output time. Both give the
// same bits (the same products and sums in the same order); `cvode` is the stock path, kept as the
// reference the other is checked against (tests/sim/ode/integrator_test.cpp).
enum class DenseOutput {
  cvode,      // CVodeGetDky at every output
  nordsieck,  // the polynomial evaluated here from CVODE's Nordsieck array, once CVodeGetDky has
              // shown where its vectors are (SUNDIALS' packaged library is built without
              // optimisation, and CVodeGetDky's checks and set-up cost five times the sum itself)
};

class Integrator;

// Sees every internal step CVODE takes, for whoever wants to know what happened between outputs
// (the contact islands' event times). Observing reads CVODE's interpolating polynomial and
// changes no number of the integration.
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  // After a successful step from t_begin_s to t_end_s, whose end state is x_end: inside the step,
  // integrator.dense_state gives the state anywhere in [t_begin_s, t_end_s]. Steps follow each
  // other without gaps from a restart.
  virtual void on_step(const Integrator& integrator, double t_begin_s, double t_end_s,
                       std::span<const double> x_end) = 0;
  // The integration starts again at (t_s, x) (a reinit, a reset, the return to the last good
  // state after a failure, or the observer being attached): steps go on from t_s.
  virtual void on_restart(double t_s, std::span<const double> x) = 0;
};

class Integrator {
 public:
  // kernels: the fixed-size CVODE kernels to use if the system's state size is among them.
  Integrator(OdeSystem& system, double t0_s, std::span<const double> x0, const ValidSolverOptions& options,
             const CvodeKernels& kernels = CvodeKernels(), DenseOutput dense_output = DenseOutput::nordsieck);
  // Checks the options first (ValidSolverOptions::check: InputError naming the option).
  Integrator(OdeSystem& system, double t0_s, std::span<const double> x0, const SolverOptions& options,
             const CvodeKernels& kernels = CvodeKernels(), DenseOutput dense_output = DenseOutput::nordsieck);
  ~Integrator();
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  // Integrates to exactly t_out_s: a stop time is set, so CVODE never steps past it (unless an
  // earlier interpolate_to already took it past, in which case the state is interpolated there).
  // Throws SolverError; on failure t() and x() are those before the call.
  void advance_to(double t_out_s);
  // Dense output: CVODE steps on until its own time reaches t_out_s (possibly beyond it, never
  // beyond stop_s >= t_out_s, which it lands on exactly, unless an earlier call already took it
  // past stop_s) and the state at t_out_s comes from its interpolating polynomial, accurate to
  // the same tolerances as the steps. The steps then depend
  // only on restarts and stops, never on where outputs are taken, so cutting an interval into
  // several calls changes no bit of the result. first_output_s (> t()) is the output time CVODE
  // sizes its first step by after a restart (ignored otherwise); callers that want cut-invariance
  // pass one that does not depend on the cut. Throws SolverError as advance_to does, and
  // invalid_argument for a stop before t_out_s or a first output not after t(). Steps count
  // against max_num_steps until reset_step_budget() or a restart, not per call, so that the
  // budget does not depend on the cut either.
  void interpolate_to(double t_out_s, double stop_s = std::numeric_limits<double>::infinity(),
                      double first_output_s = std::numeric_limits<double>::quiet_NaN());
  void reset_step_budget();
  // Restart the multistep history at the current (t, x): call after an input discontinuity.
  void reinit();
  // Replace the state (e.g. a restored snapshot) and restart at it.
  void reset(double t_s, std::span<const double> x);

  // Whether CVODE has taken no step since the last (re)start: only then does the next output's
  // first_output_s mean anything (callers may skip computing it otherwise).
  bool at_restart() const;
  // Calls the observer after every step and restart from now on (null: none); the observer must
  // outlive the integrator or be detached first. Its on_restart hears the current (t, x) at once.
  void set_step_observer(StepObserver* observer);
  // The state at t_s from CVODE's interpolating polynomial of its last step (what interpolate_to
  // gives there), t_s within that step: for a StepObserver's on_step. Throws SolverError outside it.
  void dense_state(double t_s, std::span<double> out) const;

  double t() const;
  std::span<const double> x() const;
  IntegratorStats stats() const;
  const SolverOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace twomr::sim
