#pragma once
// CVODE kernels compiled for one state size N known at compile time: the serial vector operations
// CVODE calls most, the copy and "c A + I" of its dense matrix, and a dense LU solver. With N fixed
// the loops have constant bounds, which the compiler unrolls completely; SUNDIALS' own serial
// N_VLinearSum instead dispatches among special cases before each loop, and its back-substitution
// loops over run-time bounds. The arithmetic and its order are SUNDIALS' (the LU keeps its
// algorithm: partial pivoting by rows, column-major), so the results agree with SUNDIALS' stock
// code, which stays the integrator's path for every size without fixed kernels and the reference
// these are checked against.
//
// Which sizes get kernels is not this library's business: whoever builds an Integrator passes a
// CvodeKernels registry (twomr/ode/integrator.hpp) made here by fixed_size_cvode_kernels<N...>(),
// in a source that links twomr_ode_fixed_size_kernels (these templates need SUNDIALS' headers).
#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <cstddef>
#include <type_traits>
#include <utility>
#include <vector>

#include "twomr/ode/integrator.hpp"

namespace twomr::sim::kernels {

// The pivots of one LU solver: the caller owns them and keeps them alive as long as the solver;
// the SUNLinearSolver itself is freed by SUNLinSolFree (which leaves them alone).
struct DenseLuState {
  std::vector<sunindextype> pivots;
  std::vector<sunindextype> permutation;  // of pivots, for lu_solve_permuted
  sunindextype last_flag = 0;
};

// The kernels of one state size, as the integrator installs them.
struct FixedSizeKernels {
  sunindextype size;
  // Points the hot operations of a serial vector of this size at the kernels. CVODE clones every
  // vector it needs from the one given to CVodeInit, and a clone copies the operations, so setting
  // them on that one vector covers all of CVODE's.
  void (*use_vector_ops)(N_Vector v);
  // The same for the copy and the "c A + I" of a dense size x size matrix: CVODE calls them through
  // the matrix it was given, at every Jacobian update and every change of the step size.
  void (*use_matrix_ops)(SUNMatrix a);
  // A direct SUNLinearSolver on a SUNDenseMatrix of this size; its pivots live in `state`.
  SUNLinearSolver (*make_lu_solver)(SUNContext context, DenseLuState& state);
  // CVODE's interpolating polynomial at order q (1 to 5) from the data of its Nordsieck vectors
  // zn[0..q] and the coefficients c[0..q]: z = c_q zn[q], then z = c_j zn[j] + z for j = q - 1, ...,
  // 0, CVodeGetDky's sum (DenseOutput::nordsieck); z is none of zn.
  void (*nordsieck_sum)(int q, const double* c, const double* const* zn, double* z);
};

// The row interchanges of `pivots` as one permutation: row i of P b is b[permutation[i]].
void lu_permutation(const sunindextype* pivots, sunindextype n, sunindextype* permutation);

// The size-independent operations of the LU solver object (cvode_kernels.cpp).
SUNLinearSolver make_lu_solver_shell(SUNContext context, DenseLuState& state, sunindextype n);
DenseLuState& state_of(SUNLinearSolver s);

template <sunindextype N>
using Size = std::integral_constant<sunindextype, N>;

inline double* data(N_Vector v) { return NV_DATA_S(v); }

// z = a x + b y; z may be x or y. CVODE's Nordsieck predictor and updates mostly pass b = 1, and
// often a = 1 too; those skip multiplications by one, which are exact, so the bits are the same.
template <sunindextype N>
inline void linear_sum_sized(double a, const double* xd, double b, const double* yd, double* zd) {
  if (b == 1.0) {
    if (a == 1.0) {
      for (sunindextype i = 0; i < N; ++i) zd[i] = xd[i] + yd[i];
    } else {
      for (sunindextype i = 0; i < N; ++i) zd[i] = a * xd[i] + yd[i];
    }
  } else {
    for (sunindextype i = 0; i < N; ++i) zd[i] = a * xd[i] + b * yd[i];
  }
}

template <sunindextype N>
void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  linear_sum_sized<N>(a, data(x), b, data(y), data(z));
}

template <sunindextype N>
void scale(realtype c, N_Vector x, N_Vector z) {
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < N; ++i) zd[i] = c * xd[i];
}

template <sunindextype N>
void constant(realtype c, N_Vector z) {
  double* zd = data(z);
  for (sunindextype i = 0; i < N; ++i) zd[i] = c;
}

// The fused operations, with the arithmetic and order of SUNDIALS' fallbacks for vectors without
// them (N_VLinearCombination: z = c0 X0, then z = ci Xi + z; N_VScaleAddMulti: Zi = ai x + Yi;
// N_VScaleVectorArray: Zi = ci Xi), vector after vector as they do, so that any aliasing among the
// vectors means the same; what they save is a call through the operation table per vector.
template <sunindextype N>
int linear_combination(int nvec, realtype* c, N_Vector* X, N_Vector z) {
  double* zd = data(z);
  const double* x0 = data(X[0]);
  for (sunindextype i = 0; i < N; ++i) zd[i] = c[0] * x0[i];
  for (int k = 1; k < nvec; ++k) linear_sum_sized<N>(c[k], data(X[k]), 1.0, zd, zd);
  return 0;
}

template <sunindextype N>
int scale_add_multi(int nvec, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const double* xd = data(x);
  for (int k = 0; k < nvec; ++k) linear_sum_sized<N>(a[k], xd, 1.0, data(Y[k]), data(Z[k]));
  return 0;
}

template <sunindextype N>
int scale_vector_array(int nvec, realtype* c, N_Vector* X, N_Vector* Z) {
  for (int k = 0; k < nvec; ++k) {
    const double* xd = data(X[k]);
    double* zd = data(Z[k]);
    for (sunindextype i = 0; i < N; ++i) zd[i] = c[k] * xd[i];
  }
  return 0;
}

// CVODE's error weights, once a step: 1 / (rtol |y| + atol) from abs, linear sum and inverse.
template <sunindextype N>
void absolute(N_Vector x, N_Vector z) {
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < N; ++i) zd[i] = std::abs(xd[i]);
}

template <sunindextype N>
void inverse(N_Vector x, N_Vector z) {
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < N; ++i) zd[i] = 1.0 / xd[i];
}

template <sunindextype N>
realtype weighted_square_sum(N_Vector x, N_Vector w) {
  const double* xd = data(x);
  const double* wd = data(w);
  double sum = 0;
  for (sunindextype i = 0; i < N; ++i) {
    const double p = xd[i] * wd[i];
    sum += p * p;
  }
  return sum;
}

template <sunindextype N>
realtype weighted_rms_norm(N_Vector x, N_Vector w) {
  return std::sqrt(weighted_square_sum<N>(x, w) / static_cast<double>(N));
}

template <sunindextype N>
void use_vector_ops(N_Vector v) {
  v->ops->nvlinearsum = &linear_sum<N>;
  v->ops->nvscale = &scale<N>;
  v->ops->nvconst = &constant<N>;
  v->ops->nvwsqrsumlocal = &weighted_square_sum<N>;
  v->ops->nvwrmsnorm = &weighted_rms_norm<N>;
  v->ops->nvabs = &absolute<N>;
  v->ops->nvinv = &inverse<N>;
  v->ops->nvlinearcombination = &linear_combination<N>;
  v->ops->nvscaleaddmulti = &scale_add_multi<N>;
  v->ops->nvscalevectorarray = &scale_vector_array<N>;
}

// B = A, both dense (CVODE saving the Jacobian it just computed).
inline int matrix_copy(SUNMatrix a, SUNMatrix b) {
  const sunindextype entries = SUNDenseMatrix_LData(a);
  if (SUNDenseMatrix_LData(b) != entries) return SUNMAT_ILL_INPUT;
  const double* ad = SUNDenseMatrix_Data(a);
  double* bd = SUNDenseMatrix_Data(b);
  for (sunindextype i = 0; i < entries; ++i) bd[i] = ad[i];
  return SUNMAT_SUCCESS;
}

// A = c A + I (CVODE forming I - gamma J).
inline int matrix_scale_add_identity(realtype c, SUNMatrix a) {
  const sunindextype rows = SUNDenseMatrix_Rows(a), columns = SUNDenseMatrix_Columns(a);
  double* ad = SUNDenseMatrix_Data(a);
  for (sunindextype j = 0; j < columns; ++j) {
    double* col_j = ad + j * rows;
    for (sunindextype i = 0; i < rows; ++i) col_j[i] *= c;
    if (j < rows) col_j[j] += 1;
  }
  return SUNMAT_SUCCESS;
}

template <sunindextype N>
void use_matrix_ops(SUNMatrix a);

// CVODE keeps its saved Jacobian in a clone of the matrix it was given; the clone gets these
// operations too, since copying the saved Jacobian back is the more frequent of the two copies.
template <sunindextype N>
SUNMatrix matrix_clone(SUNMatrix a) {
  SUNMatrix b = SUNMatClone_Dense(a);
  if (b != nullptr) use_matrix_ops<N>(b);
  return b;
}

template <sunindextype N>
void use_matrix_ops(SUNMatrix a) {
  a->ops->copy = &matrix_copy;
  a->ops->scaleaddi = &matrix_scale_add_identity;
  a->ops->clone = &matrix_clone<N>;
}

// LU factorisation with partial pivoting of the column-major N x N matrix `a`, in place (L below
// the diagonal with a unit diagonal, U on and above it); pivots[k] is the row swapped with row k.
// Returns 0, or k + 1 if the k-th pivot is exactly zero (singular), as SUNDlsMat_denseGETRF does,
// with the same operations in the same order: the same bits.
template <sunindextype N>
sunindextype lu_factor(double* a, sunindextype* pivots) {
  for (sunindextype k = 0; k < N; ++k) {
    double* col_k = a + k * N;
    sunindextype pivot = k;
    double largest = std::abs(col_k[k]);
    for (sunindextype i = k + 1; i < N; ++i) {
      if (std::abs(col_k[i]) > largest) {
        largest = std::abs(col_k[i]);
        pivot = i;
      }
    }
    pivots[k] = pivot;
    if (col_k[pivot] == 0) return k + 1;
    if (pivot != k) {
      for (sunindextype j = 0; j < N; ++j) std::swap(a[j * N + pivot], a[j * N + k]);
    }
    const double inverse = 1.0 / col_k[k];
    for (sunindextype i = k + 1; i < N; ++i) col_k[i] *= inverse;
    for (sunindextype j = k + 1; j < N; ++j) {
      double* col_j = a + j * N;
      const double a_kj = col_j[k];
      if (a_kj == 0) continue;  // the Jacobians of bond graphs are sparse
      for (sunindextype i = k + 1; i < N; ++i) col_j[i] -= a_kj * col_k[i];
    }
  }
  return 0;
}

namespace solve {

// One solve per Newton iteration, so the hot one: fully unrolled, with the solution in a local
// array indexed only by constants once unrolled, so that it lives in registers. The row
// interchanges are therefore applied as one gather through `permutation` (lu_permutation) while b
// is read, not as swaps at run-time indices, which would pin the array to memory. The arithmetic
// and its order are those of SUNDlsMat_denseGETRS, so the results are the same bits.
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
TWOMR_INLINE void forward([[maybe_unused]] const double* a, [[maybe_unused]] double* x, Indices<K...>) {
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
TWOMR_INLINE void backward([[maybe_unused]] const double* a, [[maybe_unused]] double* x, Indices<R...>) {
  (eliminate_above<N, N - 1 - R>(a, x, Upto<N - 1 - R>{}), ...);  // k = N-1, ..., 1
}

template <sunindextype N, sunindextype... I>
TWOMR_INLINE void store(const double* x, double* x_out, Indices<I...>) {
  ((x_out[I] = x[I]), ...);
}

#undef TWOMR_INLINE

}  // namespace solve

// Solves A x = b with the factors of lu_factor<N> and their interchanges as one permutation
// (lu_permutation); x may be b.
template <sunindextype N>
void lu_solve_permuted(const double* __restrict a, const sunindextype* __restrict permutation, const double* b,
                       double* x_out) {
  double x[N];
  solve::gather<N>(permutation, b, x, solve::Upto<N>{});
  solve::forward<N>(a, x, solve::Upto<N - 1>{});
  solve::backward<N>(a, x, solve::Upto<N - 1>{});
  x[0] /= a[0];
  solve::store<N>(x, x_out, solve::Upto<N>{});
}

template <sunindextype N>
int lu_setup(SUNLinearSolver s, SUNMatrix a) {
  DenseLuState& state = state_of(s);
  if (SUNDenseMatrix_Rows(a) != N || SUNDenseMatrix_Columns(a) != N ||
      static_cast<sunindextype>(state.pivots.size()) != N) {
    state.last_flag = SUNLS_ILL_INPUT;
    return SUNLS_ILL_INPUT;
  }
  state.last_flag = lu_factor<N>(SUNDenseMatrix_Data(a), state.pivots.data());
  if (state.last_flag == 0) lu_permutation(state.pivots.data(), N, state.permutation.data());
  // A zero pivot is recoverable for CVODE: it retries with a smaller step.
  return state.last_flag > 0 ? SUNLS_LUFACT_FAIL : SUNLS_SUCCESS;
}

template <sunindextype N>
int lu_solve_op(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype /*tol*/) {
  DenseLuState& state = state_of(s);
  lu_solve_permuted<N>(SUNDenseMatrix_Data(a), state.permutation.data(), data(b), data(x));
  state.last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

template <sunindextype N>
SUNLinearSolver make_dense_lu_solver(SUNContext context, DenseLuState& state) {
  SUNLinearSolver s = make_lu_solver_shell(context, state, N);
  if (s == nullptr) return nullptr;
  s->ops->setup = &lu_setup<N>;
  s->ops->solve = &lu_solve_op<N>;
  return s;
}

template <sunindextype N, int Q>
void nordsieck_sum_sized(const double* c, const double* const* zn, double* __restrict z) {
  for (sunindextype i = 0; i < N; ++i) {
    double sum = c[Q] * zn[Q][i];
    for (int j = Q - 1; j >= 0; --j) sum = c[j] * zn[j][i] + sum;
    z[i] = sum;
  }
}

template <sunindextype N>
void nordsieck_sum(int q, const double* c, const double* const* zn, double* z) {
  switch (q) {
    case 1: return nordsieck_sum_sized<N, 1>(c, zn, z);
    case 2: return nordsieck_sum_sized<N, 2>(c, zn, z);
    case 3: return nordsieck_sum_sized<N, 3>(c, zn, z);
    case 4: return nordsieck_sum_sized<N, 4>(c, zn, z);
    default: return nordsieck_sum_sized<N, 5>(c, zn, z);
  }
}

template <sunindextype N>
inline constexpr FixedSizeKernels fixed_size = {N, &use_vector_ops<N>, &use_matrix_ops<N>,
                                                &make_dense_lu_solver<N>, &nordsieck_sum<N>};

}  // namespace twomr::sim::kernels

namespace twomr::sim {

// The registry of the fixed sizes N...: the kernels of each are instantiated where this is called.
template <std::size_t... N>
CvodeKernels fixed_size_cvode_kernels() {
  static_assert(((N > 0) && ...), "a state size is at least 1");
  return CvodeKernels({&kernels::fixed_size<static_cast<sunindextype>(N)>...});
}

}  // namespace twomr::sim
