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

// z = a x + b y; z may be x or y. CVODE's Nordsieck predictor and updates mostly pass b = 1, and
// often a = 1 too; those skip multiplications by one, which are exact, so the bits are the same.
template <typename Size>
void linear_sum_sized(double a, const double* xd, double b, const double* yd, double* zd, Size n) {
  if (b == 1.0) {
    if (a == 1.0) {
      for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + yd[i];
    } else {
      for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + yd[i];
    }
  } else {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
  }
}

void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const double* xd = data(x);
  const double* yd = data(y);
  double* zd = data(z);
  for_state_size(length(x), [&](auto n) { linear_sum_sized(a, xd, b, yd, zd, n); });
}

void scale(realtype c, N_Vector x, N_Vector z) {
  const double* xd = data(x);
  double* zd = data(z);
  for_state_size(length(x), [&](auto n) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
  });
}

void constant(realtype c, N_Vector z) {
  double* zd = data(z);
  for_state_size(length(z), [&](auto n) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = c;
  });
}

// The fused operations, with the arithmetic and order of SUNDIALS' fallbacks for vectors without
// them (N_VLinearCombination: z = c0 X0, then z = ci Xi + z; N_VScaleAddMulti: Zi = ai x + Yi;
// N_VScaleVectorArray: Zi = ci Xi), vector after vector as they do, so that any aliasing among the
// vectors means the same; what they save is a call through the operation table per vector.
int linear_combination(int nvec, realtype* c, N_Vector* X, N_Vector z) {
  double* zd = data(z);
  for_state_size(length(z), [&](auto n) {
    const double* x0 = data(X[0]);
    for (sunindextype i = 0; i < n; ++i) zd[i] = c[0] * x0[i];
    for (int k = 1; k < nvec; ++k) linear_sum_sized(c[k], data(X[k]), 1.0, zd, zd, n);
  });
  return 0;
}

int scale_add_multi(int nvec, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const double* xd = data(x);
  for_state_size(length(x), [&](auto n) {
    for (int k = 0; k < nvec; ++k) linear_sum_sized(a[k], xd, 1.0, data(Y[k]), data(Z[k]), n);
  });
  return 0;
}

int scale_vector_array(int nvec, realtype* c, N_Vector* X, N_Vector* Z) {
  for_state_size(length(X[0]), [&](auto n) {
    for (int k = 0; k < nvec; ++k) {
      const double* xd = data(X[k]);
      double* zd = data(Z[k]);
      for (sunindextype i = 0; i < n; ++i) zd[i] = c[k] * xd[i];
    }
  });
  return 0;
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
  double sum = 0;
  for_state_size(length(x), [&](auto n) {
    for (sunindextype i = 0; i < n; ++i) {
      const double p = xd[i] * wd[i];
      sum += p * p;
    }
  });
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
  if (state.last_flag == 0) lu_permutation(state.pivots.data(), n, state.permutation.data());
  // A zero pivot is recoverable for CVODE: it retries with a smaller step.
  return state.last_flag > 0 ? SUNLS_LUFACT_FAIL : SUNLS_SUCCESS;
}

int lu_solve_op(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype /*tol*/) {
  DenseLuState& state = state_of(s);
  lu_solve_permuted(SUNDenseMatrix_Data(a), SUNDenseMatrix_Columns(a), state.pivots.data(),
                    state.permutation.data(), data(b), data(x));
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
  v->ops->nvlinearcombination = &linear_combination;
  v->ops->nvscaleaddmulti = &scale_add_multi;
  v->ops->nvscalevectorarray = &scale_vector_array;
}

void use_fast_matrix_ops(SUNMatrix a) {
  a->ops->copy = &matrix_copy;
  a->ops->scaleaddi = &matrix_scale_add_identity;
  a->ops->clone = &matrix_clone;
}

namespace {

// The factorisation of lu_factor for any n, and for a size known at compile time (then the loops
// have constant bounds and GCC unrolls the inner ones). Same operations in the same order: the
// same bits either way.
template <typename Size>
sunindextype lu_factor_sized(double* a, Size n, sunindextype* pivots) {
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
      if (a_kj == 0) continue;  // the Jacobians of bond graphs are sparse
      for (sunindextype i = k + 1; i < n; ++i) col_j[i] -= a_kj * col_k[i];
    }
  }
  return 0;
}

}  // namespace

sunindextype lu_factor(double* a, sunindextype n, sunindextype* pivots) {
  sunindextype result = 0;
  for_state_size(n, [&](auto size) { result = lu_factor_sized(a, size, pivots); });
  return result;
}

namespace {

// One solve per Newton iteration, so the hot one: fully unrolled for the TWOMR sizes, with the
// solution in a local array indexed only by constants once unrolled, so that it lives in registers.
// The row interchanges are therefore applied as one gather through `permutation` (lu_permutation)
// while b is read, not as swaps at run-time indices, which would pin the array to memory (they made
// a solve ~800 instructions at n = 11 to 14). The arithmetic and its order are those of lu_solve, so
// the results are the same bits. x may be b.
template <sunindextype... I>
using Indices = std::integer_sequence<sunindextype, I...>;
template <sunindextype N>
using Upto = std::make_integer_sequence<sunindextype, N>;

// Every loop below is a fold over compile-time indices: GCC does not unroll the triangular nest by
// itself, and one index known only at run time would pin the array to memory.
#define TWOMR_INLINE inline __attribute__((always_inline))

template <sunindextype N, sunindextype... I>
TWOMR_INLINE void gather(const sunindextype* permutation, const double* b, double* x, Indices<I...>) {
  ((x[I] = b[permutation[I]]), ...);
}

// x[i] -= L(i, k) x[k] for i > k.
template <sunindextype N, sunindextype K, sunindextype... I>
TWOMR_INLINE void eliminate_below(const double* a, double* x, Indices<I...>) {
  const double x_k = x[K];
  ((x[K + 1 + I] -= a[K * N + K + 1 + I] * x_k), ...);
}
template <sunindextype N, sunindextype... K>
TWOMR_INLINE void forward(const double* a, double* x, Indices<K...>) {
  (eliminate_below<N, K>(a, x, Upto<N - 1 - K>{}), ...);
}

// x[k] /= U(k, k), then x[i] -= U(i, k) x[k] for i < k.
template <sunindextype N, sunindextype K, sunindextype... I>
TWOMR_INLINE void eliminate_above(const double* a, double* x, Indices<I...>) {
  x[K] /= a[K * N + K];
  const double x_k = x[K];
  ((x[I] -= a[K * N + I] * x_k), ...);
}
template <sunindextype N, sunindextype... R>
TWOMR_INLINE void backward(const double* a, double* x, Indices<R...>) {
  (eliminate_above<N, N - 1 - R>(a, x, Upto<N - 1 - R>{}), ...);  // k = N-1, ..., 1
}

template <sunindextype N, sunindextype... I>
TWOMR_INLINE void store(const double* x, double* x_out, Indices<I...>) {
  ((x_out[I] = x[I]), ...);
}

#undef TWOMR_INLINE

template <sunindextype N>
void lu_solve_fixed(const double* __restrict a, const sunindextype* __restrict permutation, const double* b,
                    double* x_out) {
  double x[N];
  gather<N>(permutation, b, x, Upto<N>{});
  forward<N>(a, x, Upto<N - 1>{});
  backward<N>(a, x, Upto<N - 1>{});
  x[0] /= a[0];
  store<N>(x, x_out, Upto<N>{});
}

}  // namespace

void lu_solve(const double* a, sunindextype n, const sunindextype* pivots, double* b) {
  for (sunindextype k = 0; k < n; ++k) {
    if (pivots[k] != k) std::swap(b[k], b[pivots[k]]);
  }
  for (sunindextype k = 0; k + 1 < n; ++k) {
    const double* col_k = a + k * n;
    const double x_k = b[k];
    for (sunindextype i = k + 1; i < n; ++i) b[i] -= col_k[i] * x_k;
  }
  for (sunindextype k = n - 1; k > 0; --k) {
    const double* col_k = a + k * n;
    b[k] /= col_k[k];
    const double x_k = b[k];
    for (sunindextype i = 0; i < k; ++i) b[i] -= col_k[i] * x_k;
  }
  b[0] /= a[0];
}

void lu_permutation(const sunindextype* pivots, sunindextype n, sunindextype* permutation) {
  for (sunindextype i = 0; i < n; ++i) permutation[i] = i;
  for (sunindextype k = 0; k < n; ++k) std::swap(permutation[k], permutation[pivots[k]]);
}

void lu_solve_permuted(const double* a, sunindextype n, const sunindextype* pivots,
                       const sunindextype* permutation, const double* b, double* x) {
  switch (n) {
    case 11:
      lu_solve_fixed<11>(a, permutation, b, x);
      return;
    case 14:
      lu_solve_fixed<14>(a, permutation, b, x);
      return;
    default:
      if (x != b) {
        for (sunindextype i = 0; i < n; ++i) x[i] = b[i];
      }
      lu_solve(a, n, pivots, x);
  }
}

SUNLinearSolver make_dense_lu_solver(SUNContext context, DenseLuState& state, sunindextype n) {
  state.pivots.assign(static_cast<std::size_t>(n), 0);  // before the C object: may throw
  state.permutation.assign(static_cast<std::size_t>(n), 0);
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
