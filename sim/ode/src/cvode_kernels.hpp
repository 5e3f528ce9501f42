#pragma once
// Kernels for CVODE on the small systems twomr integrates (9 to 14 states per robot).
//
// Measured on the circle experiment (callgrind, one 2 s run, 309 steps): SUNDIALS' serial
// N_VLinearSum took 25 % of all instructions (~260 per call on 11 entries: it dispatches among nine
// special cases before looping) and the dense solver's back-substitution (SUNDlsMat_denseGETRS)
// 15 % (~3,500 per solve). These replacements do the same arithmetic in plain loops the compiler
// sees whole; the LU keeps SUNDIALS' algorithm (partial pivoting by rows, column-major), so its
// results agree with SUNDIALS' to the rounding of a multiply-add.
#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include <vector>

namespace twomr::sim::kernels {

// Points the hot operations of a serial vector at the kernels below. CVODE clones every vector it
// needs from the one given to CVodeInit, and a clone copies the operations, so setting them on
// that one vector covers all of CVODE's.
void use_fast_vector_ops(N_Vector v);

// The same for the copy and the "c A + I" of a dense matrix: CVODE calls them through the matrix
// it was given, at every Jacobian update and every change of the step size.
void use_fast_matrix_ops(SUNMatrix a);

// LU factorisation with partial pivoting of the column-major n x n matrix `a`, in place (L below
// the diagonal with a unit diagonal, U on and above it); pivots[k] is the row swapped with row k.
// Returns 0, or k + 1 if the k-th pivot is exactly zero (singular), as SUNDlsMat_denseGETRF does.
sunindextype lu_factor(double* a, sunindextype n, sunindextype* pivots);
// Solves A x = b with the factors of lu_factor; b is overwritten with x.
void lu_solve(const double* a, sunindextype n, const sunindextype* pivots, double* b);
// The row interchanges of `pivots` as one permutation: row i of P b is b[permutation[i]].
void lu_permutation(const sunindextype* pivots, sunindextype n, sunindextype* permutation);
// lu_solve with the interchanges given both ways (the permutation is what the unrolled sizes use):
// x = A^-1 b, bit for bit as lu_solve computes it; x may be b.
void lu_solve_permuted(const double* a, sunindextype n, const sunindextype* pivots,
                       const sunindextype* permutation, const double* b, double* x);

// A direct SUNLinearSolver on a SUNDenseMatrix using lu_factor / lu_solve. The pivots live in
// `state`, which the caller owns and must keep alive as long as the solver; the SUNLinearSolver
// itself is freed by SUNLinSolFree (which leaves `state` alone).
struct DenseLuState {
  std::vector<sunindextype> pivots;
  std::vector<sunindextype> permutation;  // of pivots, for lu_solve_permuted
  sunindextype last_flag = 0;
};
SUNLinearSolver make_dense_lu_solver(SUNContext context, DenseLuState& state, sunindextype n);

}  // namespace twomr::sim::kernels
