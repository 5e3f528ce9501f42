// CVODE integration of an OdeSystem (SUNDIALS 6.4).
//
//   x' = f(t, x), x(t0) = x0, with f and (optionally) df/dx from the OdeSystem.
//   Method: variable-order BDF, Newton iteration, dense direct linear solver on a dense
//   SUNMatrix: twomr's LU and serial vector kernels for the state sizes of the CvodeKernels given
//   (cvode_kernels.hpp says why), SUNDIALS' stock ones for any other size.
//   Jacobian: the system's analytic one when it has one and the options ask for it, otherwise
//   CVODE's internal difference quotients.
//   Tolerances: scalar rtol, per-state atol_i = atol * system.atol_scale(i) (CVodeSVtolerances).
//   Output: one step per CVode call (CV_ONE_STEP) until CVODE's time reaches the output time, then
//   CVODE's interpolating polynomial there (CVodeGetDky's sum, evaluated here once CVodeGetDky has
//   shown where the Nordsieck vectors are, or CVodeGetDky itself: DenseOutput). advance_to sets the output time as the
//   stop time, so the state is at exactly that time; interpolate_to stops only where its caller
//   asks (Simulation never does), so outputs never cut a step.
//
// Every CVODE call's return code is checked where it is made. A failure throws SolverError with
// CVODE's flag name, the message CVODE reported through its error handler and the time it reached,
// after the integrator has been put back at its last good (t, x) and re-initialised there.
// Exceptions thrown by the model inside CVODE's callbacks never cross the C code: the callback
// records them and returns "unrecoverable", and advance_to converts them once CVode has returned.
#include "twomr/ode/integrator.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <type_traits>

#include "twomr/ode/cvode_kernels.hpp"
#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"
#include "sundials_handles.hpp"

namespace twomr::sim {
namespace {

struct CvodeDeleter {
  void operator()(void* memory) const { CVodeFree(&memory); }
};

using sundials::ContextPtr;
using sundials::LinearSolverPtr;
using sundials::MatrixPtr;
using sundials::VectorPtr;
using CvodePtr = std::unique_ptr<void, CvodeDeleter>;

constexpr int kMaxBdfOrder = 5;  // CVODE's largest BDF order (and its default)

// CVodeGetDky's sum at derivative 0, as every N_VLinearCombination of SUNDIALS and twomr does it
// (z = c0 X0, then z = ci Xi + z, vector after vector): the same products and sums in the same
// order for each entry, so any subset of entries, or all, gives the bits CVodeGetDky gives.
// Entry by entry with the number of vectors fixed, so that the sum stays in a register and the
// loop over entries vectorises; z is none of the X (CVodeGetDky's output is never one of zn).
template <int Nvec>
void combine_fixed(const double* c, const double* const* X, double* __restrict z, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    double sum = c[0] * X[0][i];
    for (std::size_t k = 1; k < static_cast<std::size_t>(Nvec); ++k) sum = c[k] * X[k][i] + sum;
    z[i] = sum;
  }
}

void combine(int nvec, const double* c, const double* const* X, double* z, std::size_t n) {
  switch (nvec) {
    case 1: return combine_fixed<1>(c, X, z, n);
    case 2: return combine_fixed<2>(c, X, z, n);
    case 3: return combine_fixed<3>(c, X, z, n);
    case 4: return combine_fixed<4>(c, X, z, n);
    case 5: return combine_fixed<5>(c, X, z, n);
    default: return combine_fixed<kMaxBdfOrder + 1>(c, X, z, n);
  }
}

// The same sum with the vectors given by their index j in zn and c_j by power: z = c_q zn[q], then
// z = c_j zn[j] + z for j = q - 1, ..., 0 (CVodeGetDky's X_k is zn[q - k]).
template <int Q>
void nordsieck_sum_fixed(const double* c, const double* const* zn, double* __restrict z, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    double sum = c[Q] * zn[Q][i];
    for (int j = Q - 1; j >= 0; --j) sum = c[j] * zn[j][i] + sum;
    z[i] = sum;
  }
}

void nordsieck_sum(int q, const double* c, const double* const* zn, double* z, std::size_t n) {
  switch (q) {
    case 1: return nordsieck_sum_fixed<1>(c, zn, z, n);
    case 2: return nordsieck_sum_fixed<2>(c, zn, z, n);
    case 3: return nordsieck_sum_fixed<3>(c, zn, z, n);
    case 4: return nordsieck_sum_fixed<4>(c, zn, z, n);
    default: return nordsieck_sum_fixed<kMaxBdfOrder>(c, zn, z, n);
  }
}

// The content of the vector CVodeGetDky writes into under DenseOutput::nordsieck. CVodeGetDky
// passes the Nordsieck vectors zn[q], ..., zn[0] to the N_VLinearCombination of that vector; its
// combination (record_and_combine) notes where their data are before it sums into `out`. CVODE
// allocates zn once, at CVodeInit, and neither steps, order changes nor CVodeReInit move them, so
// what one call shows stays true for the life of the CVODE memory.
struct NordsieckVectors {
  double* out = nullptr;  // the integrator's y: the interpolated state goes there
  std::size_t n = 0;
  std::array<const double*, kMaxBdfOrder + 1> zn{};  // data of zn[0..known]
  int known = -1;                                   // the highest j whose zn[j] has been seen
};

int record_and_combine(int nvec, realtype* c, N_Vector* X, N_Vector z) {
  auto& v = *static_cast<NordsieckVectors*>(z->content);
  std::array<const double*, kMaxBdfOrder + 1> data{};
  if (nvec < 1 || nvec > kMaxBdfOrder + 1) return -1;  // not CVodeGetDky's call: it never has more
  const int q = nvec - 1;
  for (int j = 0; j < nvec; ++j) data[static_cast<std::size_t>(j)] = N_VGetArrayPointer(X[j]);
  for (int j = 0; j <= q; ++j) v.zn[static_cast<std::size_t>(q - j)] = data[static_cast<std::size_t>(j)];
  v.known = std::max(v.known, q);
  combine(nvec, c, data.data(), v.out, v.n);
  return 0;
}

// Times in messages are the exact doubles: a user compares them with the times they asked for.
std::string format_time(double t) { return format_number(t); }

std::string flag_name(int flag) { return sundials::take_flag_name(CVodeGetReturnFlagName(flag), flag); }

using sundials::describe;

}  // namespace

struct Integrator::Impl {
  Impl(OdeSystem& system_, const SolverOptions& options_, DenseOutput dense_output_)
      : system(system_), options(options_), n(system_.state_size()), dense_output(dense_output_) {}

  OdeSystem& system;
  SolverOptions options;
  std::size_t n;
  DenseOutput dense_output;
  NordsieckVectors nordsieck;  // the content of `recorder`
  // The fixed-size kernels' sum for this state size, if there are such kernels.
  void (*fixed_nordsieck_sum)(int q, const double* c, const double* const* zn, double* z) = nullptr;
  // The polynomial CVODE holds, as its getters report it after each step (read once a step rather
  // than at every output): its time tn, and the last step's size and order (0: none since the
  // last (re)start, when CVODE holds only the state at tn).
  double cvode_tn = 0;
  double step_h = 0;
  int step_order = 0;

  double t = 0;               // last good time (s)
  std::vector<double> x;      // last good state
  IntegratorStats base_stats;  // counters accumulated before the last CVodeReInit (which zeroes them)

  // Filled by the callbacks during one CVode call.
  std::exception_ptr callback_error;
  std::string last_error_message;
  std::string last_warning_message;

  kernels::DenseLuState lu_state;  // linear_solver's pivots (fixed-size kernels): declared first, so it outlives it
  long budget_steps = 0;  // steps counted against options.max_num_steps since the last reset
  StepObserver* observer = nullptr;  // not owned
  const Integrator* owner = nullptr;  // the Integrator this is the state of, for the observer
  const kernels::FixedSizeKernels* fixed = nullptr;  // the vector kernels of y, if any

  // Creation order; members are destroyed in reverse, so CVODE memory goes first, the context last.
  ContextPtr context;
  VectorPtr y;
  double* y_data = nullptr;  // y's entries
  VectorPtr recorder;  // what CVodeGetDky writes into under DenseOutput::nordsieck (into y's data),
                       // until it has shown every zn
  VectorPtr abstol;
  MatrixPtr matrix;
  LinearSolverPtr linear_solver;
  CvodePtr cvode;
  VectorPtr dense;  // dense_state's output, made with the first observer

  std::span<double> view(N_Vector v) const { return {N_VGetArrayPointer(v), n}; }

  static int rhs_callback(realtype t_s, N_Vector y_now, N_Vector ydot, void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      const std::span<double> xdot = self->view(ydot);
      self->system.rhs(t_s, self->view(y_now), xdot);
      // A non-finite derivative is usually a step too large for the model: let CVODE retry smaller.
      for (double value : xdot) {
        if (!std::isfinite(value)) return 1;
      }
      return 0;
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;
    }
  }

  static int jacobian_callback(realtype t_s, N_Vector y_now, N_Vector /*fy*/, SUNMatrix jac,
                               void* user_data, N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      if (SUNMatZero(jac) != SUNMAT_SUCCESS) return -1;
      const std::span<double> entries{SUNDenseMatrix_Data(jac), self->n * self->n};
      self->system.jacobian(t_s, self->view(y_now), entries);
      for (double value : entries) {
        if (!std::isfinite(value)) return 1;
      }
      return 0;
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;
    }
  }

  static void error_handler(int error_code, const char* /*module*/, const char* function, char* msg,
                            void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      std::string text = std::string(function != nullptr ? function : "CVODE") + ": " +
                         (msg != nullptr ? msg : "");
      if (error_code == CV_WARNING) {
        self->last_warning_message = std::move(text);
      } else {
        self->last_error_message = std::move(text);
      }
    } catch (...) {
      // Out of memory while copying a message: the return flag still reports the failure.
    }
  }

  // Turns a failed CVODE setup call into a SolverError at the current time.
  void check(int flag, const char* call) const {
    if (flag >= 0) return;
    std::string message = std::string(call) + " failed: " + flag_name(flag);
    if (!last_error_message.empty()) message += ": " + last_error_message;
    throw SolverError(message, t, flag);
  }
  void check_pointer(const void* pointer, const char* call) const {
    if (pointer == nullptr) throw SolverError(std::string(call) + " failed (out of memory)", t, CV_MEM_FAIL);
  }

  IntegratorStats current_stats() const {
    long steps = 0, rhs = 0, rhs_ls = 0, jac = 0, nonlinear = 0, error_fails = 0;
    void* mem = cvode.get();
    check(CVodeGetNumSteps(mem, &steps), "CVodeGetNumSteps");
    check(CVodeGetNumRhsEvals(mem, &rhs), "CVodeGetNumRhsEvals");
    check(CVodeGetNumLinRhsEvals(mem, &rhs_ls), "CVodeGetNumLinRhsEvals");
    check(CVodeGetNumJacEvals(mem, &jac), "CVodeGetNumJacEvals");
    check(CVodeGetNumNonlinSolvIters(mem, &nonlinear), "CVodeGetNumNonlinSolvIters");
    check(CVodeGetNumErrTestFails(mem, &error_fails), "CVodeGetNumErrTestFails");
    IntegratorStats stats = base_stats;
    stats.steps += steps;
    stats.rhs_evals += rhs + rhs_ls;
    stats.jacobian_evals += jac;
    stats.nonlinear_iters += nonlinear;
    stats.error_test_fails += error_fails;
    return stats;
  }

  void integrate(const char* caller, double t_out_s, double stop_s, double first_output_s);
  // y, now the state at t_out_s, becomes (t, x) once it has been checked.
  void take_output(double t_out_s);

  // y = CVODE's interpolating polynomial at t_out_s, as CVodeGetDky computes it: s = (t - tn) / h,
  // c_j = s^j (j multiplications by s), the sum over j = q, ..., 0 of c_j zn[j]. After a step
  // (and only after one: never at a restart) the polynomial's order and step are the last step's,
  // which CVodeGetLastOrder and CVodeGetLastStep report (step_order, step_h). False (nothing written) when zn[q] has not
  // been seen yet or t_out_s is outside the last step: CVodeGetDky's turn, with its own checks.
  bool evaluate_nordsieck(double t_out_s) const {
    const int q = step_order;
    if (q < 1 || q > nordsieck.known) return false;
    const double tn = cvode_tn, h = step_h;
    // Inside CVodeGetDky's window (the last step, which it widens by round-off) or not at all.
    if (!(h > 0 && t_out_s >= tn - h && t_out_s <= tn)) return false;
    // CVodeGetDky's c_j: 1 times s, j times, which is c_{j-1} s.
    const double s = (t_out_s - tn) / h;
    std::array<double, kMaxBdfOrder + 1> c;
    c[0] = 1.0;
    for (std::size_t j = 1; j <= static_cast<std::size_t>(q); ++j) c[j] = c[j - 1] * s;
    if (fixed_nordsieck_sum != nullptr) {
      fixed_nordsieck_sum(q, c.data(), nordsieck.zn.data(), nordsieck.out);
    } else {
      nordsieck_sum(q, c.data(), nordsieck.zn.data(), nordsieck.out, n);
    }
    return true;
  }
  [[noreturn]] void fail(int flag, double t_reached);

  // Restarts CVODE at the last good (t, x).
  void restart() {
    budget_steps = 0;
    cvode_tn = t;
    step_order = 0;
    base_stats = current_stats();
    std::copy(x.begin(), x.end(), view(y.get()).begin());
    last_error_message.clear();
    check(CVodeReInit(cvode.get(), t, y.get()), "CVodeReInit");
    ++base_stats.reinits;
    if (observer != nullptr) observer->on_restart(t, x);
  }
};

ValidSolverOptions ValidSolverOptions::check(const SolverOptions& options) {
  auto positive = [](double value, const char* name) {
    if (!(std::isfinite(value) && value > 0)) {
      throw InputError(name, std::string(name) + " must be finite and > 0 (got " + format_number(value) + ")");
    }
  };
  positive(options.rtol, "rtol");
  positive(options.atol, "atol");
  if (!(std::isfinite(options.max_step_s) && options.max_step_s >= 0)) {
    throw InputError("max_step", "max_step must be finite and > 0, or 0 for unlimited (got " +
                                     format_number(options.max_step_s) + ")");
  }
  if (options.max_num_steps <= 0) {
    throw InputError("max_num_steps",
                     "max_num_steps must be > 0 (got " + std::to_string(options.max_num_steps) + ")");
  }
  return ValidSolverOptions(options);
}

Integrator::Integrator(OdeSystem& system, double t0_s, std::span<const double> x0, const SolverOptions& options,
                       const CvodeKernels& kernels, DenseOutput dense_output)
    : Integrator(system, t0_s, x0, ValidSolverOptions::check(options), kernels, dense_output) {}

Integrator::Integrator(OdeSystem& system, double t0_s, std::span<const double> x0,
                       const ValidSolverOptions& valid_options, const CvodeKernels& kernels, DenseOutput dense_output)
    : impl_(std::make_unique<Impl>(system, valid_options, dense_output)) {
  Impl& s = *impl_;
  const SolverOptions& options = valid_options;
  if (s.n == 0) throw std::invalid_argument("Integrator: the system has no states");
  if (x0.size() != s.n) {
    throw std::invalid_argument("Integrator: initial state has " + std::to_string(x0.size()) +
                                " entries, the system " + std::to_string(s.n));
  }
  if (!std::isfinite(t0_s)) throw std::invalid_argument("Integrator: initial time is not finite");
  s.t = t0_s;
  s.cvode_tn = t0_s;
  s.x.assign(x0.begin(), x0.end());
  const auto length = static_cast<sunindextype>(s.n);

  SUNContext context = nullptr;
  if (SUNContext_Create(nullptr, &context) != 0 || context == nullptr) {
    throw SolverError("SUNContext_Create failed", t0_s, CV_MEM_FAIL);
  }
  s.context.reset(context);

  const kernels::FixedSizeKernels* fixed = kernels.for_size(s.n);
  s.owner = this;
  s.fixed = fixed;
  s.y.reset(N_VNew_Serial(length, context));
  s.check_pointer(s.y.get(), "N_VNew_Serial");
  if (fixed != nullptr) fixed->use_vector_ops(s.y.get());
  s.y_data = N_VGetArrayPointer(s.y.get());
  std::copy(x0.begin(), x0.end(), s.view(s.y.get()).begin());

  if (dense_output == DenseOutput::nordsieck) {
    // An empty vector with only the one operation CVodeGetDky calls at derivative 0; destroying
    // it frees the vector and its operations, not the content (a member of Impl).
    s.recorder.reset(N_VNewEmpty(context));
    s.check_pointer(s.recorder.get(), "N_VNewEmpty");
    s.nordsieck.out = s.y_data;
    s.nordsieck.n = s.n;
    s.recorder->content = &s.nordsieck;
    s.recorder->ops->nvlinearcombination = &record_and_combine;
    s.recorder->ops->nvdestroy = &N_VFreeEmpty;
    if (fixed != nullptr) s.fixed_nordsieck_sum = fixed->nordsieck_sum;
  }

  s.abstol.reset(N_VNew_Serial(length, context));
  s.check_pointer(s.abstol.get(), "N_VNew_Serial");
  if (fixed != nullptr) fixed->use_vector_ops(s.abstol.get());
  const std::span<double> abstol = s.view(s.abstol.get());
  for (std::size_t i = 0; i < s.n; ++i) {
    const double scale = system.atol_scale(i);
    if (!(std::isfinite(scale) && scale > 0)) {
      throw std::invalid_argument("Integrator: atol_scale(" + std::to_string(i) + ") must be > 0");
    }
    abstol[i] = options.atol * scale;
  }

  s.matrix.reset(SUNDenseMatrix(length, length, context));
  s.check_pointer(s.matrix.get(), "SUNDenseMatrix");
  if (fixed != nullptr) {
    fixed->use_matrix_ops(s.matrix.get());
    s.linear_solver.reset(fixed->make_lu_solver(context, s.lu_state));
    s.check_pointer(s.linear_solver.get(), "SUNLinSolNewEmpty");
  } else {
    s.linear_solver.reset(SUNLinSol_Dense(s.y.get(), s.matrix.get(), context));
    s.check_pointer(s.linear_solver.get(), "SUNLinSol_Dense");
  }

  s.cvode.reset(CVodeCreate(CV_BDF, context));
  s.check_pointer(s.cvode.get(), "CVodeCreate");
  void* mem = s.cvode.get();
  // The handler goes in first so that every later failure comes with CVODE's own words, and so
  // that CVODE never prints to stderr (a server's stderr is not the user's).
  s.check(CVodeSetErrHandlerFn(mem, &Impl::error_handler, &s), "CVodeSetErrHandlerFn");
  s.check(CVodeSetUserData(mem, &s), "CVodeSetUserData");
  s.check(CVodeInit(mem, &Impl::rhs_callback, t0_s, s.y.get()), "CVodeInit");
  s.check(CVodeSVtolerances(mem, options.rtol, s.abstol.get()), "CVodeSVtolerances");
  s.check(CVodeSetLinearSolver(mem, s.linear_solver.get(), s.matrix.get()), "CVodeSetLinearSolver");
  if (options.analytic_jacobian && system.has_jacobian()) {
    s.check(CVodeSetJacFn(mem, &Impl::jacobian_callback), "CVodeSetJacFn");
  }
  s.check(CVodeSetMaxNumSteps(mem, options.max_num_steps), "CVodeSetMaxNumSteps");
  if (options.max_step_s > 0) s.check(CVodeSetMaxStep(mem, options.max_step_s), "CVodeSetMaxStep");
}

Integrator::~Integrator() = default;

void Integrator::set_step_observer(StepObserver* observer) {
  Impl& s = *impl_;
  if (observer != nullptr && !s.dense) {
    s.dense.reset(N_VNew_Serial(static_cast<sunindextype>(s.n), s.context.get()));
    s.check_pointer(s.dense.get(), "N_VNew_Serial");
    if (s.fixed != nullptr) s.fixed->use_vector_ops(s.dense.get());
  }
  s.observer = observer;
  if (observer != nullptr) observer->on_restart(s.t, s.x);
}

void Integrator::dense_state(double t_s, std::span<double> out) const {
  const Impl& s = *impl_;
  if (out.size() != s.n) throw std::invalid_argument("Integrator::dense_state: wrong state size");
  if (!s.dense) throw std::logic_error("Integrator::dense_state: no step observer");
  const int flag = CVodeGetDky(s.cvode.get(), t_s, 0, s.dense.get());
  if (flag < 0) {
    throw SolverError("CVodeGetDky failed at t = " + format_time(t_s) + " s: " + flag_name(flag), t_s, flag);
  }
  const std::span<const double> values = s.view(s.dense.get());
  std::copy(values.begin(), values.end(), out.begin());
}

void Integrator::advance_to(double t_out_s) {
  impl_->budget_steps = 0;
  impl_->integrate("advance_to", t_out_s, t_out_s, t_out_s);
}

void Integrator::interpolate_to(double t_out_s, double stop_s, double first_output_s) {
  if (std::isnan(stop_s) || stop_s < t_out_s) {
    throw std::invalid_argument("Integrator::interpolate_to: stop time " + format_time(stop_s) +
                                " s is before the output time " + format_time(t_out_s) + " s");
  }
  if (std::isnan(first_output_s)) first_output_s = t_out_s;
  if (!(first_output_s > impl_->t)) {
    throw std::invalid_argument("Integrator::interpolate_to: first output time " + format_time(first_output_s) +
                                " s is not after the current time " + format_time(impl_->t) + " s");
  }
  impl_->integrate("interpolate_to", t_out_s, stop_s, first_output_s);
}

void Integrator::reset_step_budget() { impl_->budget_steps = 0; }

void Integrator::Impl::integrate(const char* caller, double t_out_s, double stop_s, double first_output_s) {
  if (!std::isfinite(t_out_s)) throw std::invalid_argument(std::string("Integrator::") + caller + ": time is not finite");
  if (t_out_s < t) {
    throw std::invalid_argument(std::string("Integrator::") + caller + ": t = " + format_time(t_out_s) +
                                " s is before the current time " + format_time(t) + " s");
  }
  if (t_out_s == t) return;
  // Within the step CVODE has taken already (a controller tick between two samples, say): only
  // the polynomial to evaluate, no CVODE call.
  if (dense_output == DenseOutput::nordsieck && t_out_s <= cvode_tn && evaluate_nordsieck(t_out_s)) {
    last_error_message.clear();
    last_warning_message.clear();
    take_output(t_out_s);
    return;
  }
  void* mem = cvode.get();
  const realtype t_internal = cvode_tn;
  // An interval at round-off level right after a restart is below what CVODE can resolve (it
  // reports CV_TOO_CLOSE); the state cannot change measurably over it.
  const double too_close = 4 * std::numeric_limits<double>::epsilon() * std::max(std::abs(t), std::abs(t_out_s));
  if (t_internal <= t && t_out_s - t <= too_close) {
    t = t_out_s;
    return;
  }

  callback_error = nullptr;
  last_error_message.clear();
  last_warning_message.clear();
  if (t_internal < t_out_s) {
    // CVODE has no way to clear a stop time in 6.4; the largest double is one it never reaches.
    const double stop = std::isfinite(stop_s) ? stop_s : std::numeric_limits<double>::max();
    check(CVodeSetStopTime(mem, stop), "CVodeSetStopTime");
  }
  // CVODE sizes its first step after a restart by the distance to this time; one within
  // round-off of t would make it give up (CV_TOO_CLOSE) however far the output is.
  if (first_output_s - t <= too_close) first_output_s = t_out_s;
  // One step per CVode call: the loop, not CVODE's output logic, decides when to stop, so that
  // where the outputs are taken never changes a step.
  realtype t_reached = t_internal;
  while (t_reached < t_out_s) {
    if (budget_steps >= options.max_num_steps) {
      const std::string message = "CVode failed at t = " + format_time(t_reached) +
                                  " s: CV_TOO_MUCH_WORK: more than max_num_steps = " +
                                  std::to_string(options.max_num_steps) + " steps on the way to t = " +
                                  format_time(t_out_s) + " s";
      restart();
      throw SolverError(message, t_reached, CV_TOO_MUCH_WORK);
    }
    const int flag = CVode(mem, first_output_s, y.get(), &t_reached, CV_ONE_STEP);
    ++budget_steps;
    if (flag < 0 || callback_error) fail(flag, t_reached);
    // When the error norm overflows (inputs near the double range), CVODE can pick h = 0 and
    // report success while the state never moved; that is a failure, not a result.
    realtype h_last = 0;
    check(CVodeGetLastStep(mem, &h_last), "CVodeGetLastStep");
    if (!(std::isfinite(h_last) && h_last > 0)) {
      std::string message = "CVode reported success at t = " + format_time(t_reached) +
                            " s but its last step size is " + format_time(h_last) + " s";
      if (!last_warning_message.empty()) message += " (" + last_warning_message + ")";
      restart();
      throw SolverError(message, std::min<double>(t_reached, t_out_s), CV_UNRECOGNIZED_ERR);
    }
    // One step returns CVODE's own time, except at a stop, which it returns instead (the two may
    // differ by round-off).
    cvode_tn = t_reached;
    if (flag == CV_TSTOP_RETURN) check(CVodeGetCurrentTime(mem, &cvode_tn), "CVodeGetCurrentTime");
    check(CVodeGetLastOrder(mem, &step_order), "CVodeGetLastOrder");
    step_h = h_last;
    // In one-step mode CVODE leaves the step's end state in y.
    if (observer != nullptr) observer->on_step(*owner, t_reached - h_last, t_reached, view(y.get()));
    if (flag == CV_TSTOP_RETURN) break;
  }
  // At a stop CVODE's own time may differ from it by round-off; the output is the stop itself.
  if (t_reached < t_out_s && !(std::abs(t_reached - t_out_s) <= 1e-10 * std::max(1.0, std::abs(t_out_s)))) {
    const std::string message = "CVode stopped at t = " + format_time(t_reached) + " s, short of t = " +
                                format_time(t_out_s) + " s";
    restart();
    throw SolverError(message, t_reached, CV_UNRECOGNIZED_ERR);
  }
  int dky = CV_SUCCESS;
  if (dense_output == DenseOutput::cvode) {
    dky = CVodeGetDky(mem, t_out_s, 0, y.get());
  } else if (!evaluate_nordsieck(t_out_s)) {
    dky = CVodeGetDky(mem, t_out_s, 0, recorder ? recorder.get() : y.get());
    // Once every zn CVODE can use has been seen, the recorder has nothing left to show (and its
    // table of operations is most of an integrator's memory beyond CVODE's own).
    if (nordsieck.known == kMaxBdfOrder) recorder.reset();
  }
  if (dky < 0) {
    std::string message = "CVodeGetDky failed at t = " + format_time(t_out_s) + " s: " + flag_name(dky);
    if (!last_error_message.empty()) message += ": " + last_error_message;
    restart();
    throw SolverError(message, t_out_s, dky);
  }
  take_output(t_out_s);
}

void Integrator::Impl::take_output(double t_out_s) {
  const std::span<const double> y_out{y_data, n};
  if (!std::all_of(y_out.begin(), y_out.end(), [](double v) { return std::isfinite(v); })) {
    std::string message = "CVode reported success at t = " + format_time(t_out_s) + " s but the state is not finite";
    if (!last_warning_message.empty()) message += " (" + last_warning_message + ")";
    restart();
    throw SolverError(message, t_out_s, CV_UNRECOGNIZED_ERR);
  }
  t = t_out_s;
  std::copy(y_out.begin(), y_out.end(), x.begin());
}

// Puts the integrator back at its last good (t, x) and throws the failure of a CVode call.
void Integrator::Impl::fail(int flag, double t_reached) {
  std::string message;
  if (callback_error) {
    message = "model evaluation failed at t = " + format_time(t_reached) + " s: " + describe(callback_error) +
              " (" + flag_name(flag) + ")";
  } else {
    message = "CVode failed at t = " + format_time(t_reached) + " s: " + flag_name(flag);
    if (!last_error_message.empty()) {
      message += ": " + last_error_message;
    } else if (!last_warning_message.empty()) {
      message += ": " + last_warning_message;
    }
  }
  const std::exception_ptr model_error = callback_error;
  callback_error = nullptr;
  restart();
  // Exceptions that are not std::exception are not ours to translate.
  try {
    if (model_error) std::rethrow_exception(model_error);
  } catch (const std::exception&) {
  }
  throw SolverError(message, t_reached, flag < 0 ? flag : CV_UNRECOGNIZED_ERR);
}

void Integrator::reinit() { impl_->restart(); }

void Integrator::reset(double t_s, std::span<const double> x) {
  Impl& s = *impl_;
  if (x.size() != s.n) throw std::invalid_argument("Integrator::reset: wrong state size");
  if (!std::isfinite(t_s)) throw std::invalid_argument("Integrator::reset: time is not finite");
  s.t = t_s;
  std::copy(x.begin(), x.end(), s.x.begin());
  s.restart();
}

bool Integrator::at_restart() const { return impl_->step_order == 0; }
double Integrator::t() const { return impl_->t; }
std::span<const double> Integrator::x() const { return impl_->x; }
IntegratorStats Integrator::stats() const { return impl_->current_stats(); }
const SolverOptions& Integrator::options() const { return impl_->options; }

}  // namespace twomr::sim
