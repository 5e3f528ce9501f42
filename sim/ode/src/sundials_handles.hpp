#pragma once
// One RAII owner per kind of SUNDIALS handle, shared by the CVODE and IDA integrators: each handle
// is freed by its owner, in reverse order of creation when the owners are members declared in order.
#include <cstdlib>
#include <exception>
#include <memory>
#include <string>
#include <type_traits>

#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nvector.h>
#include <sundials/sundials_types.h>

namespace twomr::sim::sundials {

static_assert(std::is_same_v<realtype, double>, "twomr expects SUNDIALS built with double precision");

struct ContextDeleter {
  void operator()(SUNContext context) const { SUNContext_Free(&context); }
};
struct VectorDeleter {
  void operator()(N_Vector vector) const { N_VDestroy(vector); }
};
struct MatrixDeleter {
  void operator()(SUNMatrix matrix) const { SUNMatDestroy(matrix); }
};
struct LinearSolverDeleter {
  void operator()(SUNLinearSolver solver) const { SUNLinSolFree(solver); }
};

using ContextPtr = std::unique_ptr<std::remove_pointer_t<SUNContext>, ContextDeleter>;
using VectorPtr = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;
using MatrixPtr = std::unique_ptr<std::remove_pointer_t<SUNMatrix>, MatrixDeleter>;
using LinearSolverPtr = std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, LinearSolverDeleter>;

// A return flag's name from CVodeGetReturnFlagName / IDAGetReturnFlagName, which hand back a
// malloc'ed string that the caller frees (null: the flag is named by its number).
inline std::string take_flag_name(char* name, int flag) {
  if (name == nullptr) return "flag " + std::to_string(flag);
  std::string result(name);
  std::free(name);
  return result;
}

// What a user callback threw, for the message of the solver failure it caused.
inline std::string describe(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "unknown exception";
  }
}

}  // namespace twomr::sim::sundials
