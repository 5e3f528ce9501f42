// Vector operations and a small dense LU solver for CVODE; see cvode_kernels.hpp for why.
#include "cvode_kernels.hpp"

#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <type_traits>
#include <utility>

namespace twomr::sim::kernels {
namespace {

double* data(N_Vector v) { return NV_DATA_S(v); }
sunindextype length(N_Vector v) { return NV_LENGTH_S(v); }

// The state sizes of the TWOMR models (torque drive 11, voltage drive 14, each with its two energy
// states) get loops of a length known at compile time, which the compiler unrolls completely; any
// other size takes the same loop with the length at run time.
template <typename Kernel>
void for_state_size(sunindextype n, Kernel&& kernel) {
  switch (n) {
    case 11:
      kernel(std::integral_constant<sunindextype, 11>{});
      break;
    case 14:
      kernel(std::integral_constant<sunindextype, 14>{});
      break;
    default:
      kernel(n);
  }
}

// z = a x + b y; z may be x or y.
void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const double* xd = data(x);
  const double* yd = data(y);
  double* zd = data(z);
  for_state_size(length(x), [&](auto n) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
  });
}

void scale(realtype c, N_Vector x, N_Vector z) {
  const double* xd = data(x);
  double* zd = data(z);
  const sunindextype n = length(x);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}

void constant(realtype c, N_Vector z) {
  double* zd = data(z);
  const sunindextype n = length(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}

// CVODE's error weights, once a step: 1 / (rtol |y| + atol) from abs, linear sum and inverse.
void absolute(N_Vector x, N_Vector z) {
  const double* xd = data(x);
  double* zd = data(z);
  for_state_size(length(x), [&](auto n) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = std::abs(xd[i]);
  });
}

void inverse(N_Vector x, N_Vector z) {
  const double* xd = data(x);
  double* zd = data(z);
  for_state_size(length(x), [&](auto n) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
  });
}

realtype weighted_square_sum(N_Vector x, N_Vector w) {
  const double* xd = data(x);
  const double* wd = data(w);
  const sunindextype n = length(x);
  double sum = 0;
  for (sunindextype i = 0; i < n; ++i) {
    const double p = xd[i] * wd[i];
    sum += p * p;
  }
  return sum;
}

realtype weighted_rms_norm(N_Vector x, N_Vector w) {
  return std::sqrt(weighted_square_sum(x, w) / static_cast<double>(length(x)));
}

// B = A, both dense n x n (CVODE saving the Jacobian it just computed).
int matrix_copy(SUNMatrix a, SUNMatrix b) {
  const sunindextype entries = SUNDenseMatrix_LData(a);
  if (SUNDenseMatrix_LData(b) != entries) return SUNMAT_ILL_INPUT;
  const double* ad = SUNDenseMatrix_Data(a);
  double* bd = SUNDenseMatrix_Data(b);
  for (sunindextype i = 0; i < entries; ++i) bd[i] = ad[i];
  return SUNMAT_SUCCESS;
}

// A = c A + I (CVODE forming I - gamma J).
int matrix_scale_add_identity(realtype c, SUNMatrix a) {
  const sunindextype rows = SUNDenseMatrix_Rows(a), columns = SUNDenseMatrix_Columns(a);
  double* ad = SUNDenseMatrix_Data(a);
  for (sunindextype j = 0; j < columns; ++j) {
    double* col_j = ad + j * rows;
    for (sunindextype i = 0; i < rows; ++i) col_j[i] *= c;
    if (j < rows) col_j[j] += 1;
  }
  return SUNMAT_SUCCESS;
}

// CVODE keeps its saved Jacobian in a clone of the matrix it was given; the clone gets these
// operations too, since copying the saved Jacobian back is the more frequent of the two copies.
SUNMatrix matrix_clone(SUNMatrix a) {
  SUNMatrix b = SUNMatClone_Dense(a);
  if (b != nullptr) use_fast_matrix_ops(b);
  return b;
}

DenseLuState& state_of(SUNLinearSolver s) { return *static_cast<DenseLuState*>(s->content); }

SUNLinearSolver_Type lu_type(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID lu_id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int lu_initialize(SUNLinearSolver s) {
  state_of(s).last_flag = 0;
  return SUNLS_SUCCESS;
}

int lu_setup(SUNLinearSolver s, SUNMatrix a) {
  DenseLuState& state = state_of(s);
  const sunindextype n = SUNDenseMatrix_Columns(a);
  if (SUNDenseMatrix_Rows(a) != n || static_cast<sunindextype>(state.pivots.size()) != n) {
    state.last_flag = SUNLS_ILL_INPUT;
    return SUNLS_ILL_INPUT;
  }
  state.last_flag = lu_factor(SUNDenseMatrix_Data(a), n, state.pivots.data());
  // A zero pivot is recoverable for CVODE: it retries with a smaller step.
  return state.last_flag > 0 ? SUNLS_LUFACT_FAIL : SUNLS_SUCCESS;
}

int lu_solve_op(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype /*tol*/) {
  DenseLuState& state = state_of(s);
  const sunindextype n = SUNDenseMatrix_Columns(a);
  double* xd = data(x);
  const double* bd = data(b);
  if (xd != bd) {
    for (sunindextype i = 0; i < n; ++i) xd[i] = bd[i];
  }
  lu_solve(SUNDenseMatrix_Data(a), n, state.pivots.data(), xd);
  state.last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

sunindextype lu_last_flag(SUNLinearSolver s) { return state_of(s).last_flag; }

int lu_free(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  s->content = nullptr;  // owned by the caller
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

}  // namespace

void use_fast_vector_ops(N_Vector v) {
  v->ops->nvlinearsum = &linear_sum;
  v->ops->nvscale = &scale;
  v->ops->nvconst = &constant;
  v->ops->nvwsqrsumlocal = &weighted_square_sum;
  v->ops->nvwrmsnorm = &weighted_rms_norm;
  v->ops->nvabs = &absolute;
  v->ops->nvinv = &inverse;
}

void use_fast_matrix_ops(SUNMatrix a) {
  a->ops->copy = &matrix_copy;
  a->ops->scaleaddi = &matrix_scale_add_identity;
  a->ops->clone = &matrix_clone;
}

sunindextype lu_factor(double* a, sunindextype n, sunindextype* pivots) {
  for (sunindextype k = 0; k < n; ++k) {
    double* col_k = a + k * n;
    sunindextype pivot = k;
    double largest = std::abs(col_k[k]);
    for (sunindextype i = k + 1; i < n; ++i) {
      if (std::abs(col_k[i]) > largest) {
        largest = std::abs(col_k[i]);
        pivot = i;
      }
    }
    pivots[k] = pivot;
    if (col_k[pivot] == 0) return k + 1;
    if (pivot != k) {
      for (sunindextype j = 0; j < n; ++j) std::swap(a[j * n + pivot], a[j * n + k]);
    }
    const double inverse = 1.0 / col_k[k];
    for (sunindextype i = k + 1; i < n; ++i) col_k[i] *= inverse;
    for (sunindextype j = k + 1; j < n; ++j) {
      double* col_j = a + j * n;
      const double a_kj = col_j[k];
      if (a_kj == 0) continue;
      for (sunindextype i = k + 1; i < n; ++i) col_j[i] -= a_kj * col_k[i];
    }
  }
  return 0;
}

namespace {

// One solve per Newton iteration, so the hot one: fully unrolled for the TWOMR sizes, with the
// right-hand side in a local array so that it can live in registers (b may alias nothing, but
// through a pointer the compiler cannot know that).
template <typename Size>
void lu_solve_sized(const double* __restrict a, Size n, const sunindextype* __restrict pivots,
                    double* __restrict b) {
  constexpr bool fixed = !std::is_same_v<Size, sunindextype>;
  double local[fixed ? static_cast<std::size_t>(Size{}) : 1];
  double* x = b;
  if constexpr (fixed) {
    for (sunindextype i = 0; i < n; ++i) local[i] = b[i];
    x = local;
  }
  for (sunindextype k = 0; k < n; ++k) {
    if (pivots[k] != k) std::swap(x[k], x[pivots[k]]);
  }
  for (sunindextype k = 0; k + 1 < n; ++k) {
    const double* col_k = a + k * n;
    const double x_k = x[k];
    for (sunindextype i = k + 1; i < n; ++i) x[i] -= col_k[i] * x_k;
  }
  for (sunindextype k = n - 1; k > 0; --k) {
    const double* col_k = a + k * n;
    x[k] /= col_k[k];
    const double x_k = x[k];
    for (sunindextype i = 0; i < k; ++i) x[i] -= col_k[i] * x_k;
  }
  x[0] /= a[0];
  if constexpr (fixed) {
    for (sunindextype i = 0; i < n; ++i) b[i] = local[i];
  }
}

}  // namespace

void lu_solve(const double* a, sunindextype n, const sunindextype* pivots, double* b) {
  for_state_size(n, [&](auto size) { lu_solve_sized(a, size, pivots, b); });
}

SUNLinearSolver make_dense_lu_solver(SUNContext context, DenseLuState& state, sunindextype n) {
  state.pivots.assign(static_cast<std::size_t>(n), 0);  // before the C object: may throw
  state.last_flag = 0;
  SUNLinearSolver s = SUNLinSolNewEmpty(context);
  if (s == nullptr) return nullptr;
  s->content = &state;
  s->ops->gettype = &lu_type;
  s->ops->getid = &lu_id;
  s->ops->initialize = &lu_initialize;
  s->ops->setup = &lu_setup;
  s->ops->solve = &lu_solve_op;
  s->ops->lastflag = &lu_last_flag;
  s->ops->free = &lu_free;
  return s;
}

}  // namespace twomr::sim::kernels
