// IDA integration of a DaeSystem (SUNDIALS 6.4).
//
//   F(t, y, y') = 0, y(t0) = y0 with consistent y0 and y'(t0) from IDACalcIC (IDA_YA_YDP_INIT:
//   the differential components of y0 are kept). Method: variable-order BDF, Newton iteration,
//   dense direct linear solver. Jacobian: the system's dF/dy + cj dF/dy' when it has one and the
//   options ask for it, otherwise IDA's difference quotients. Tolerances: scalar rtol, per-component
//   atol_i = atol * system.atol_scale(i). Output: advance_to runs IDA_NORMAL to a stop time at
//   the output time; interpolate_to steps (IDA_ONE_STEP) past it and reads IDA's interpolating
//   polynomial (IDAGetDky), stopping only where the caller says.
//
// Every IDA call's return code is checked where it is made. Exceptions thrown by the model inside
// IDA's callbacks never cross the C code: the callback records them and returns "unrecoverable".
#include "twomr/ode/ida_integrator.hpp"
#include "sundials_handles.hpp"
#include "twomr/core/format.hpp"

#include <ida/ida.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace twomr::sim {
namespace {

struct IdaDeleter {
  void operator()(void* memory) const { IDAFree(&memory); }
};

using sundials::ContextPtr;
using sundials::LinearSolverPtr;
using sundials::MatrixPtr;
using sundials::VectorPtr;
using IdaPtr = std::unique_ptr<void, IdaDeleter>;

// Times in messages are the exact doubles, in their shortest form.
std::string format_time(double t) { return format_number(t); }

std::string flag_name(int flag) { return sundials::take_flag_name(IDAGetReturnFlagName(flag), flag); }

using sundials::describe;

VectorPtr new_vector(std::size_t n, SUNContext context) {
  VectorPtr v(N_VNew_Serial(static_cast<sunindextype>(n), context));
  if (!v) throw std::bad_alloc();
  return v;
}

}  // namespace

struct IdaIntegrator::Impl {
  Impl(DaeSystem& system_, const SolverOptions& options_) : system(system_), options(options_), n(system_.state_size()) {}

  DaeSystem& system;
  SolverOptions options;
  std::size_t n;

  double t = 0;                    // last good time (s)
  std::vector<double> y, yp;       // last good state and derivative
  IntegratorStats base_stats;      // counters accumulated before the last IDAReInit (which zeroes them)

  std::exception_ptr callback_error;
  std::string last_error_message;

  // Creation order; members are destroyed in reverse, so IDA memory goes first, the context last.
  ContextPtr context;
  VectorPtr yy, yyp, abstol, id;
  MatrixPtr matrix;
  LinearSolverPtr linear_solver;
  IdaPtr ida;

  void check(int flag, const char* call) const {
    if (flag < 0) {
      std::string message = std::string(call) + " failed: " + flag_name(flag);
      if (!last_error_message.empty()) message += ": " + last_error_message;
      throw SolverError(message, t, flag);
    }
  }

  static int residual(realtype t, N_Vector y, N_Vector yp, N_Vector r, void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      self->system.residual(t, {N_VGetArrayPointer(y), self->n}, {N_VGetArrayPointer(yp), self->n},
                            {N_VGetArrayPointer(r), self->n});
      for (std::size_t i = 0; i < self->n; ++i) {
        if (!std::isfinite(N_VGetArrayPointer(r)[i])) return 1;  // recoverable: IDA retries a smaller step
      }
      return 0;
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;
    }
  }

  static int jacobian(realtype t, realtype cj, N_Vector y, N_Vector yp, N_Vector /*r*/, SUNMatrix jac, void* user_data,
                      N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      // SUNDIALS' dense matrix is column-major and contiguous, as DaeSystem::jacobian writes it.
      self->system.jacobian(t, cj, {N_VGetArrayPointer(y), self->n}, {N_VGetArrayPointer(yp), self->n},
                            {SUNDenseMatrix_Data(jac), self->n * self->n});
      return 0;
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;
    }
  }

  static void error_handler(int, const char* module, const char* function, char* message, void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      self->last_error_message = std::string(module) + "/" + function + ": " + message;
    } catch (...) {
      // Out of memory while copying a message: the return flag still reports the failure.
    }
  }

  // From y, yp (the last good state): consistent initial conditions at t, first output at t1.
  // restart: IDA's history is dropped first (IDAReInit); otherwise IDAInit has just been called.
  void start(bool restart, double t1) {
    std::copy(y.begin(), y.end(), N_VGetArrayPointer(yy.get()));
    std::copy(yp.begin(), yp.end(), N_VGetArrayPointer(yyp.get()));
    if (restart) {
      base_stats = current_stats();
      ++base_stats.reinits;
      check(IDAReInit(ida.get(), t, yy.get(), yyp.get()), "IDAReInit");
    }
    if (!(t1 > t)) throw std::invalid_argument("IdaIntegrator: the first output time must be after t");
    callback_error = nullptr;
    last_error_message.clear();
    const int flag = IDACalcIC(ida.get(), IDA_YA_YDP_INIT, t1);
    if (callback_error) {
      throw SolverError("model evaluation failed while computing consistent initial conditions at t = " +
                            format_time(t) + " s: " + describe(callback_error),
                        t, flag);
    }
    check(flag, "IDACalcIC");
    check(IDAGetConsistentIC(ida.get(), yy.get(), yyp.get()), "IDAGetConsistentIC");
    std::copy_n(N_VGetArrayPointer(yy.get()), n, y.begin());
    std::copy_n(N_VGetArrayPointer(yyp.get()), n, yp.begin());
  }

  // A failed step towards t_out_s: what went wrong (the model's exception and IDA's last message
  // added to it), after going back to the last good state so that the integrator can be used again.
  [[noreturn]] void fail(std::string message, double t_reached, int flag, double t_out_s) {
    if (callback_error) message += ": model evaluation failed: " + describe(callback_error);
    if (!last_error_message.empty()) message += ": " + last_error_message;
    const double first = t + std::max(1e-9, std::abs(t_out_s - t));
    try {
      start(/*restart=*/true, first);
    } catch (const SolverError&) {
      // The last good state was consistent; a failure to restart there leaves it in y() and yp().
    }
    throw SolverError(message, t_reached, flag);
  }

  // IDA's vectors hold the state at t_out_s: it becomes the last good one.
  void accept(double t_out_s) {
    t = t_out_s;
    std::copy_n(N_VGetArrayPointer(yy.get()), n, y.begin());
    std::copy_n(N_VGetArrayPointer(yyp.get()), n, yp.begin());
  }

  IntegratorStats current_stats() const {
    long steps = 0, res = 0, jacs = 0, nli = 0, etf = 0, res_dq = 0;
    IntegratorStats s = base_stats;
    if (IDAGetNumSteps(ida.get(), &steps) < 0 || IDAGetNumResEvals(ida.get(), &res) < 0 ||
        IDAGetNumJacEvals(ida.get(), &jacs) < 0 || IDAGetNumNonlinSolvIters(ida.get(), &nli) < 0 ||
        IDAGetNumErrTestFails(ida.get(), &etf) < 0 || IDAGetNumLinResEvals(ida.get(), &res_dq) < 0) {
      throw std::logic_error("IdaIntegrator: IDA statistics unavailable");
    }
    s.steps += steps;
    s.rhs_evals += res + res_dq;
    s.jacobian_evals += jacs;
    s.nonlinear_iters += nli;
    s.error_test_fails += etf;
    return s;
  }
};

IdaIntegrator::IdaIntegrator(DaeSystem& system, double t0_s, std::span<const double> y0, std::span<const double> yp0,
                             const SolverOptions& options, double first_output_s)
    : impl_(std::make_unique<Impl>(system, options)) {
  Impl& w = *impl_;
  if (y0.size() != w.n || yp0.size() != w.n) throw std::invalid_argument("IdaIntegrator: y0/yp0 size mismatch");
  if (w.n == 0) throw std::invalid_argument("IdaIntegrator: empty system");
  w.t = t0_s;
  w.y.assign(y0.begin(), y0.end());
  w.yp.assign(yp0.begin(), yp0.end());

  SUNContext context = nullptr;
  if (SUNContext_Create(nullptr, &context) != 0 || context == nullptr) throw std::runtime_error("SUNContext_Create failed");
  w.context.reset(context);
  w.yy = new_vector(w.n, context);
  w.yyp = new_vector(w.n, context);
  w.abstol = new_vector(w.n, context);
  w.id = new_vector(w.n, context);
  const std::vector<bool> differential = system.differential();
  if (differential.size() != w.n) throw std::invalid_argument("IdaIntegrator: differential() size mismatch");
  for (std::size_t i = 0; i < w.n; ++i) {
    N_VGetArrayPointer(w.abstol.get())[i] = options.atol * system.atol_scale(i);
    N_VGetArrayPointer(w.id.get())[i] = differential[i] ? 1.0 : 0.0;
  }
  std::copy(w.y.begin(), w.y.end(), N_VGetArrayPointer(w.yy.get()));
  std::copy(w.yp.begin(), w.yp.end(), N_VGetArrayPointer(w.yyp.get()));
  w.matrix.reset(SUNDenseMatrix(static_cast<sunindextype>(w.n), static_cast<sunindextype>(w.n), context));
  if (!w.matrix) throw std::bad_alloc();
  w.linear_solver.reset(SUNLinSol_Dense(w.yy.get(), w.matrix.get(), context));
  if (!w.linear_solver) throw std::bad_alloc();
  w.ida.reset(IDACreate(context));
  if (!w.ida) throw std::bad_alloc();
  w.check(IDASetErrHandlerFn(w.ida.get(), &Impl::error_handler, &w), "IDASetErrHandlerFn");
  w.check(IDASetUserData(w.ida.get(), &w), "IDASetUserData");
  // IDAInit comes before the settings that need IDA's vectors.
  w.check(IDAInit(w.ida.get(), &Impl::residual, w.t, w.yy.get(), w.yyp.get()), "IDAInit");
  w.check(IDASVtolerances(w.ida.get(), options.rtol, w.abstol.get()), "IDASVtolerances");
  w.check(IDASetId(w.ida.get(), w.id.get()), "IDASetId");
  w.check(IDASetMaxNumSteps(w.ida.get(), options.max_num_steps), "IDASetMaxNumSteps");
  if (options.max_step_s > 0) w.check(IDASetMaxStep(w.ida.get(), options.max_step_s), "IDASetMaxStep");
  w.check(IDASetLinearSolver(w.ida.get(), w.linear_solver.get(), w.matrix.get()), "IDASetLinearSolver");
  if (options.analytic_jacobian && system.has_jacobian()) {
    w.check(IDASetJacFn(w.ida.get(), &Impl::jacobian), "IDASetJacFn");
  }
  w.start(/*restart=*/false, first_output_s);
}

IdaIntegrator::~IdaIntegrator() = default;

void IdaIntegrator::advance_to(double t_out_s) {
  Impl& w = *impl_;
  if (!(t_out_s > w.t)) {
    if (t_out_s == w.t) return;
    throw std::invalid_argument("IdaIntegrator::advance_to: output time " + format_time(t_out_s) +
                                " s is before t = " + format_time(w.t) + " s");
  }
  w.callback_error = nullptr;
  w.last_error_message.clear();
  w.check(IDASetStopTime(w.ida.get(), t_out_s), "IDASetStopTime");
  double t_reached = w.t;
  const int flag = IDASolve(w.ida.get(), t_out_s, &t_reached, w.yy.get(), w.yyp.get(), IDA_NORMAL);
  if (flag < 0 || w.callback_error) {
    w.fail("IDASolve failed at t = " + format_time(t_reached) + " s: " + flag_name(flag), t_reached, flag, t_out_s);
  }
  w.accept(t_out_s);
}

void IdaIntegrator::interpolate_to(double t_out_s, double stop_s, double first_output_s) {
  Impl& w = *impl_;
  if (!std::isfinite(t_out_s) || t_out_s < w.t) {
    throw std::invalid_argument("IdaIntegrator::interpolate_to: output time " + format_time(t_out_s) +
                                " s is before t = " + format_time(w.t) + " s");
  }
  if (std::isnan(stop_s) || stop_s < t_out_s) {
    throw std::invalid_argument("IdaIntegrator::interpolate_to: stop time " + format_time(stop_s) +
                                " s is before the output time " + format_time(t_out_s) + " s");
  }
  if (t_out_s == w.t) return;
  void* mem = w.ida.get();
  realtype t_internal = w.t;
  w.check(IDAGetCurrentTime(mem, &t_internal), "IDAGetCurrentTime");
  w.callback_error = nullptr;
  w.last_error_message.clear();
  auto fail = [&](std::string message, double t_reached, int flag) { w.fail(std::move(message), t_reached, flag, t_out_s); };
  if (t_internal < t_out_s) w.check(IDASetStopTime(mem, stop_s), "IDASetStopTime");
  // IDA sizes its first step by the distance to the tout of its first call.
  if (!(first_output_s > w.t)) first_output_s = t_out_s;
  realtype t_reached = t_internal;
  long steps = 0;
  while (t_reached < t_out_s) {
    if (steps >= w.options.max_num_steps) {
      fail("IDASolve failed at t = " + format_time(t_reached) + " s: IDA_TOO_MUCH_WORK: more than max_num_steps = " +
               std::to_string(w.options.max_num_steps) + " steps on the way to t = " + format_time(t_out_s) + " s",
           t_reached, IDA_TOO_MUCH_WORK);
    }
    const int flag = IDASolve(mem, first_output_s, &t_reached, w.yy.get(), w.yyp.get(), IDA_ONE_STEP);
    ++steps;
    if (flag < 0 || w.callback_error) {
      fail("IDASolve failed at t = " + format_time(t_reached) + " s: " + flag_name(flag), t_reached, flag);
    }
    if (flag == IDA_TSTOP_RETURN) break;
  }
  // At a stop IDA's own time may differ from it by round-off; the output is the stop itself.
  if (t_reached < t_out_s && !(std::abs(t_reached - t_out_s) <= 1e-10 * std::max(1.0, std::abs(t_out_s)))) {
    fail("IDASolve stopped at t = " + format_time(t_reached) + " s, short of t = " + format_time(t_out_s) + " s",
         t_reached, IDA_ILL_INPUT);
  }
  const int dky0 = IDAGetDky(mem, t_out_s, 0, w.yy.get());
  const int dky1 = dky0 < 0 ? dky0 : IDAGetDky(mem, t_out_s, 1, w.yyp.get());
  if (dky1 < 0) fail("IDAGetDky failed at t = " + format_time(t_out_s) + " s: " + flag_name(dky1), t_out_s, dky1);
  const double* y_out = N_VGetArrayPointer(w.yy.get());
  if (!std::all_of(y_out, y_out + w.n, [](double v) { return std::isfinite(v); })) {
    fail("IDASolve reported success at t = " + format_time(t_out_s) + " s but the state is not finite", t_out_s,
         IDA_ILL_INPUT);
  }
  w.accept(t_out_s);
}

void IdaIntegrator::reinit(double first_output_s) { impl_->start(/*restart=*/true, first_output_s); }

double IdaIntegrator::t() const { return impl_->t; }
std::span<const double> IdaIntegrator::y() const { return impl_->y; }
std::span<const double> IdaIntegrator::yp() const { return impl_->yp; }
IntegratorStats IdaIntegrator::stats() const { return impl_->current_stats(); }

}  // namespace twomr::sim
