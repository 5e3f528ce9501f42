// The fixed-size vector, matrix and LU kernels twomr gives CVODE, against plain arithmetic and
// SUNDIALS' stock code (its serial vector, dense matrix and dense solver); the sizes are this
// test's own, instantiated here as a model layer instantiates those of its models.
#include <gtest/gtest.h>

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "twomr/ode/cvode_kernels.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim::kernels {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

class Context {
 public:
  Context() { SUNContext_Create(nullptr, &context_); }
  ~Context() { SUNContext_Free(&context_); }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  operator SUNContext() const { return context_; }

 private:
  SUNContext context_ = nullptr;
};

// A deterministic, diagonally weak (so pivoting matters) n x n matrix, column-major.
std::vector<double> test_matrix(sunindextype n, std::uint64_t seed) {
  std::vector<double> a(static_cast<std::size_t>(n * n));
  for (double& v : a) {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    v = static_cast<double>(seed >> 11) / static_cast<double>(1ull << 53) * 2.0 - 1.0;
  }
  return a;
}

template <sunindextype n>
void CheckLuAgainstSundials() {
  const std::vector<double> a = test_matrix(n, 42 + static_cast<std::uint64_t>(n));
  std::vector<double> x_true(static_cast<std::size_t>(n));
  for (sunindextype i = 0; i < n; ++i) x_true[static_cast<std::size_t>(i)] = 1.0 + 0.5 * static_cast<double>(i);
  std::vector<double> b(static_cast<std::size_t>(n), 0.0);
  for (sunindextype j = 0; j < n; ++j) {
    for (sunindextype i = 0; i < n; ++i) b[i] += a[j * n + i] * x_true[j];
  }

  std::vector<double> lu = a;
  std::vector<sunindextype> pivots(static_cast<std::size_t>(n));
  ASSERT_EQ(lu_factor<n>(lu.data(), pivots.data()), 0) << n;
  // The solver object's path (interchanges as one permutation, unrolled), into another vector and
  // in place: the same bits.
  std::vector<sunindextype> permutation(static_cast<std::size_t>(n));
  lu_permutation(pivots.data(), n, permutation.data());
  std::vector<double> x(static_cast<std::size_t>(n), -1.0), x_in_place = b;
  lu_solve_permuted<n>(lu.data(), permutation.data(), b.data(), x.data());
  lu_solve_permuted<n>(lu.data(), permutation.data(), x_in_place.data(), x_in_place.data());
  for (sunindextype i = 0; i < n; ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(x_in_place[i]), std::bit_cast<std::uint64_t>(x[i])) << n << " row " << i;
  }

  // Residual of a backward-stable LU: a small multiple of n eps |A| |x|.
  double a_norm = 0, x_norm = 0;
  for (double v : a) a_norm = std::max(a_norm, std::abs(v));
  for (double v : x) x_norm = std::max(x_norm, std::abs(v));
  for (sunindextype i = 0; i < n; ++i) {
    double r = -b[i];
    for (sunindextype j = 0; j < n; ++j) r += a[j * n + i] * x[j];
    EXPECT_LE(std::abs(r), 8.0 * static_cast<double>(n * n) * kEps * a_norm * x_norm) << n << " row " << i;
  }

  // SUNDIALS' dense LU on the same matrix: GETRF and GETRS do the same operations in the same
  // order, so the factors, the pivots and the solution are the same bits.
  Context context;
  SUNMatrix m = SUNDenseMatrix(n, n, context);
  N_Vector rhs = N_VNew_Serial(n, context);
  N_Vector sol = N_VNew_Serial(n, context);
  for (sunindextype k = 0; k < n * n; ++k) SUNDenseMatrix_Data(m)[k] = a[k];
  for (sunindextype i = 0; i < n; ++i) NV_Ith_S(rhs, i) = b[i];
  SUNLinearSolver dense = SUNLinSol_Dense(rhs, m, context);
  ASSERT_EQ(SUNLinSolSetup(dense, m), 0);
  ASSERT_EQ(SUNLinSolSolve(dense, m, sol, rhs, 0.0), 0);
  const sunindextype* sundials_pivots = static_cast<SUNLinearSolverContent_Dense>(dense->content)->pivots;
  for (sunindextype k = 0; k < n * n; ++k) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(lu[k]), std::bit_cast<std::uint64_t>(SUNDenseMatrix_Data(m)[k]))
        << n << " entry " << k;
  }
  for (sunindextype i = 0; i < n; ++i) {
    EXPECT_EQ(pivots[i], sundials_pivots[i]) << n;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(x[i]), std::bit_cast<std::uint64_t>(NV_Ith_S(sol, i))) << n << " row " << i;
  }
  SUNLinSolFree(dense);
  N_VDestroy(sol);
  N_VDestroy(rhs);
  SUNMatDestroy(m);
}

TEST(CvodeKernels, LuSolvesSystemsToRoundOffAndMatchesSundials) {
  CheckLuAgainstSundials<1>();
  CheckLuAgainstSundials<2>();
  CheckLuAgainstSundials<3>();
  CheckLuAgainstSundials<9>();
  CheckLuAgainstSundials<11>();
  CheckLuAgainstSundials<14>();
}

TEST(CvodeKernels, LuReportsTheFirstZeroPivot) {
  // Second column is twice the first: after one elimination step the rest of column 1 is zero.
  std::vector<double> a = {1, 2, 3, 2, 4, 6, 0, 1, 5};
  std::vector<sunindextype> pivots(3);
  EXPECT_EQ(lu_factor<3>(a.data(), pivots.data()), 2);
}

TEST(CvodeKernels, LinearSolverObjectSolvesAndReportsSingularity) {
  Context context;
  constexpr sunindextype n = 4;
  DenseLuState state;
  SUNLinearSolver solver = make_dense_lu_solver<n>(context, state);
  ASSERT_NE(solver, nullptr);
  EXPECT_EQ(SUNLinSolGetType(solver), SUNLINEARSOLVER_DIRECT);
  SUNMatrix m = SUNDenseMatrix(n, n, context);
  N_Vector b = N_VNew_Serial(n, context);
  N_Vector x = N_VNew_Serial(n, context);
  for (sunindextype i = 0; i < n; ++i) {
    for (sunindextype j = 0; j < n; ++j) SM_ELEMENT_D(m, i, j) = i == j ? 2.0 : 0.0;
    NV_Ith_S(b, i) = 1.0 + static_cast<double>(i);
  }
  ASSERT_EQ(SUNLinSolInitialize(solver), SUNLS_SUCCESS);
  ASSERT_EQ(SUNLinSolSetup(solver, m), SUNLS_SUCCESS);
  ASSERT_EQ(SUNLinSolSolve(solver, m, x, b, 0.0), SUNLS_SUCCESS);
  for (sunindextype i = 0; i < n; ++i) EXPECT_EQ(NV_Ith_S(x, i), 0.5 * (1.0 + static_cast<double>(i)));
  // A singular matrix is a recoverable failure for CVODE (it retries with a smaller step).
  SUNMatZero(m);
  EXPECT_GT(SUNLinSolSetup(solver, m), 0);
  EXPECT_EQ(SUNLinSolLastFlag(solver), 1);
  EXPECT_EQ(SUNLinSolFree(solver), SUNLS_SUCCESS);
  N_VDestroy(x);
  N_VDestroy(b);
  SUNMatDestroy(m);
}

TEST(CvodeKernels, VectorAndMatrixOpsComputeWhatSundialsDefines) {
  Context context;
  constexpr sunindextype n = 11;
  N_Vector x = N_VNew_Serial(n, context);
  use_vector_ops<n>(x);
  N_Vector y = N_VClone(x);  // a clone carries the operations, as CVODE's vectors do
  N_Vector z = N_VClone(x);
  for (sunindextype i = 0; i < n; ++i) {
    NV_Ith_S(x, i) = 0.25 * static_cast<double>(i) - 1.0;
    NV_Ith_S(y, i) = 3.0 - 0.5 * static_cast<double>(i);
  }
  N_VLinearSum(2.0, x, -3.0, y, z);
  for (sunindextype i = 0; i < n; ++i) EXPECT_EQ(NV_Ith_S(z, i), 2.0 * NV_Ith_S(x, i) - 3.0 * NV_Ith_S(y, i));
  // In place, z = x: the aliasing CVODE relies on.
  N_VScale(1.0, x, z);
  N_VLinearSum(1.0, z, 0.5, y, z);
  for (sunindextype i = 0; i < n; ++i) EXPECT_EQ(NV_Ith_S(z, i), NV_Ith_S(x, i) + 0.5 * NV_Ith_S(y, i));
  N_VAbs(y, z);
  for (sunindextype i = 0; i < n; ++i) EXPECT_EQ(NV_Ith_S(z, i), std::abs(NV_Ith_S(y, i)));
  N_VInv(y, z);
  for (sunindextype i = 0; i < n; ++i) EXPECT_EQ(NV_Ith_S(z, i), 1.0 / NV_Ith_S(y, i));
  N_VConst(0.5, z);
  double sum = 0;
  for (sunindextype i = 0; i < n; ++i) sum += std::pow(NV_Ith_S(x, i) * 0.5, 2);
  EXPECT_DOUBLE_EQ(N_VWrmsNorm(x, z), std::sqrt(sum / static_cast<double>(n)));
  EXPECT_DOUBLE_EQ(N_VWSqrSumLocal(x, z), sum);

  SUNMatrix a = SUNDenseMatrix(3, 3, context);
  use_matrix_ops<3>(a);
  for (sunindextype k = 0; k < 9; ++k) SUNDenseMatrix_Data(a)[k] = static_cast<double>(k);
  SUNMatrix b = SUNMatClone(a);  // CVODE's saved Jacobian is such a clone: same operations
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->ops->copy, a->ops->copy);
  EXPECT_EQ(b->ops->scaleaddi, a->ops->scaleaddi);
  ASSERT_EQ(SUNMatCopy(a, b), 0);
  ASSERT_EQ(SUNMatScaleAddI(-2.0, a), 0);
  for (sunindextype i = 0; i < 3; ++i) {
    for (sunindextype j = 0; j < 3; ++j) {
      EXPECT_EQ(SM_ELEMENT_D(b, i, j), static_cast<double>(j * 3 + i));
      EXPECT_EQ(SM_ELEMENT_D(a, i, j), -2.0 * SM_ELEMENT_D(b, i, j) + (i == j ? 1.0 : 0.0));
    }
  }
  SUNMatDestroy(b);
  SUNMatDestroy(a);
  N_VDestroy(z);
  N_VDestroy(y);
  N_VDestroy(x);
}

// The fused operations against SUNDIALS' own fallbacks (the same vectors with the fused entries of
// the operation table cleared): the same bits, including the aliasing CVODE uses (Z = Y, and the
// output among the inputs of a linear combination), at the TWOMR sizes and another one.
template <sunindextype n>
void CheckFusedOps() {
  {
    Context context;
    N_Vector fused = N_VNew_Serial(n, context);
    use_vector_ops<n>(fused);
    ASSERT_NE(fused->ops->nvlinearcombination, nullptr);
    N_Vector unfused = N_VClone(fused);
    unfused->ops->nvlinearcombination = nullptr;
    unfused->ops->nvscaleaddmulti = nullptr;
    unfused->ops->nvscalevectorarray = nullptr;
    constexpr int kVectors = 5;
    auto make = [&](N_Vector like) {
      std::vector<N_Vector> v;
      for (int k = 0; k < kVectors; ++k) {
        v.push_back(N_VClone(like));
        for (sunindextype i = 0; i < n; ++i) {
          NV_Ith_S(v.back(), i) = std::sin(1.7 * static_cast<double>(k * n + i) + 0.3) * (1.0 + static_cast<double>(k));
        }
      }
      return v;
    };
    std::vector<N_Vector> f = make(fused), u = make(unfused);
    auto same = [&](const char* what) {
      for (int k = 0; k < kVectors; ++k) {
        for (sunindextype i = 0; i < n; ++i) {
          ASSERT_EQ(std::bit_cast<std::uint64_t>(NV_Ith_S(f[k], i)), std::bit_cast<std::uint64_t>(NV_Ith_S(u[k], i)))
              << what << ", n " << n << ", vector " << k << ", entry " << i;
        }
      }
    };
    realtype c[kVectors] = {1.0, -0.37, 1.0, 2.5e-3, -1.0};
    // CVodeGetDky: z = sum of c_k X_k, z not among the X.
    ASSERT_EQ(N_VLinearCombination(3, c, f.data(), f[4]), 0);
    ASSERT_EQ(N_VLinearCombination(3, c, u.data(), u[4]), 0);
    same("linear combination");
    // z among the X (X_2 = z): each term sees z as the fallback leaves it.
    ASSERT_EQ(N_VLinearCombination(4, c, f.data(), f[2]), 0);
    ASSERT_EQ(N_VLinearCombination(4, c, u.data(), u[2]), 0);
    same("linear combination into one of its terms");
    // cvCompleteStep: zn_j += l_j acor, in place (Z = Y).
    ASSERT_EQ(N_VScaleAddMulti(4, c, f[4], f.data(), f.data()), 0);
    ASSERT_EQ(N_VScaleAddMulti(4, c, u[4], u.data(), u.data()), 0);
    same("scale-add multi");
    // cvRescale: zn_j *= eta^j, in place.
    ASSERT_EQ(N_VScaleVectorArray(kVectors, c, f.data(), f.data()), 0);
    ASSERT_EQ(N_VScaleVectorArray(kVectors, c, u.data(), u.data()), 0);
    same("scale vector array");
    // The special cases of linear_sum (b = 1, a = b = 1) and its general case.
    for (auto [a, b] : {std::pair{1.0, 1.0}, std::pair{-0.25, 1.0}, std::pair{1.0, -1.0}, std::pair{0.5, 0.5}}) {
      N_VLinearSum(a, f[0], b, f[1], f[3]);
      for (sunindextype i = 0; i < n; ++i) {
        EXPECT_EQ(NV_Ith_S(f[3], i), a * NV_Ith_S(f[0], i) + b * NV_Ith_S(f[1], i)) << a << " " << b;
      }
    }
    for (int k = 0; k < kVectors; ++k) {
      N_VDestroy(f[k]);
      N_VDestroy(u[k]);
    }
    N_VDestroy(unfused);
    N_VDestroy(fused);
  }
}

TEST(CvodeKernels, FusedOpsGiveTheBitsOfSundialsFallbacks) {
  CheckFusedOps<11>();
  CheckFusedOps<14>();
  CheckFusedOps<5>();
}

TEST(CvodeKernels, ARegistryHasTheKernelsOfItsSizesOnly) {
  const CvodeKernels kernels = fixed_size_cvode_kernels<5, 11>();
  ASSERT_NE(kernels.for_size(5), nullptr);
  ASSERT_NE(kernels.for_size(11), nullptr);
  EXPECT_EQ(kernels.for_size(5)->size, 5);
  EXPECT_EQ(kernels.for_size(11)->size, 11);
  EXPECT_EQ(kernels.for_size(6), nullptr);
  EXPECT_EQ(CvodeKernels().for_size(5), nullptr);
  EXPECT_THROW(CvodeKernels({&fixed_size<5>, &fixed_size<5>}), std::invalid_argument);
}

// Three masses on a line, joined by springs and to the walls, with a cubic spring and a viscous
// damper, so that the Newton iterations and the Jacobian updates vary with the state: 6 states.
class SpringChain : public OdeSystem {
 public:
  std::size_t state_size() const override { return 6; }
  void rhs(double, std::span<const double> x, std::span<double> xdot) override {
    for (int i = 0; i < 3; ++i) {
      const double left = i == 0 ? 0.0 : x[i - 1], right = i == 2 ? 0.0 : x[i + 1];
      xdot[i] = x[3 + i];
      xdot[3 + i] = kSpring * (left - 2 * x[i] + right) - kCubic * x[i] * x[i] * x[i] - kDamping * x[3 + i];
    }
  }
  bool has_jacobian() const override { return true; }
  void jacobian(double, std::span<const double> x, std::span<double> jac) override {
    auto at = [&](int row, int column) -> double& { return jac[static_cast<std::size_t>(column * 6 + row)]; };
    for (int i = 0; i < 3; ++i) {
      at(i, 3 + i) = 1.0;
      at(3 + i, i) = -2 * kSpring - 3 * kCubic * x[i] * x[i];
      if (i > 0) at(3 + i, i - 1) = kSpring;
      if (i < 2) at(3 + i, i + 1) = kSpring;
      at(3 + i, 3 + i) = -kDamping;
    }
  }
  std::vector<std::string> state_names() const override { return {"x1", "x2", "x3", "v1", "v2", "v3"}; }

 private:
  static constexpr double kSpring = 40.0, kCubic = 25.0, kDamping = 0.3;
};

// The fixed-size kernels change how CVODE's arithmetic is dispatched, not what it computes: a run
// with them follows SUNDIALS' stock run step for step, to the same state.
TEST(CvodeKernels, AnIntegratorWithFixedSizeKernelsFollowsTheStockOne) {
  const std::vector<double> x0 = {0.4, -0.1, 0.25, 0.0, 1.5, -0.7};
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  SpringChain stock_system, fixed_system;
  Integrator stock(stock_system, 0.0, x0, options);
  Integrator fixed(fixed_system, 0.0, x0, options, fixed_size_cvode_kernels<6>());
  for (int k = 1; k <= 40; ++k) {
    stock.advance_to(0.1 * k);
    fixed.advance_to(0.1 * k);
  }
  EXPECT_GT(stock.stats().steps, 100);
  EXPECT_EQ(fixed.stats().steps, stock.stats().steps);
  EXPECT_EQ(fixed.stats().jacobian_evals, stock.stats().jacobian_evals);
  for (std::size_t i = 0; i < x0.size(); ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(fixed.x()[i]), std::bit_cast<std::uint64_t>(stock.x()[i])) << i;
  }
}

// The integrator's own evaluation of CVODE's interpolating polynomial (DenseOutput::nordsieck) is
// CVodeGetDky's, bit for bit, with the stock kernels and the fixed-size ones: at outputs dense
// enough that several fall in one step and steps fall between outputs, across restarts (after
// which the polynomial starts again at order 1), stops and order changes.
TEST(CvodeKernels, DenseOutputFromTheNordsieckArrayIsCVodeGetDkys) {
  const std::vector<double> x0 = {0.4, -0.1, 0.25, 0.0, 1.5, -0.7};
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  for (const bool fixed : {false, true}) {
    const CvodeKernels kernels = fixed ? fixed_size_cvode_kernels<6>() : CvodeKernels();
    SpringChain reference_system, system;
    Integrator reference(reference_system, 0.0, x0, options, kernels, DenseOutput::cvode);
    Integrator integrator(system, 0.0, x0, options, kernels, DenseOutput::nordsieck);
    int outputs = 0;
    for (int k = 1; k <= 4000; ++k) {
      const double t = 0.0007 * k;
      if (k % 900 == 0) {
        reference.advance_to(t);  // a stop
        integrator.advance_to(t);
      } else {
        reference.interpolate_to(t);
        integrator.interpolate_to(t);
      }
      ASSERT_EQ(integrator.t(), reference.t());
      for (std::size_t i = 0; i < x0.size(); ++i) {
        ASSERT_EQ(std::bit_cast<std::uint64_t>(integrator.x()[i]), std::bit_cast<std::uint64_t>(reference.x()[i]))
            << "state " << i << " at t = " << t << (fixed ? " (fixed-size kernels)" : " (stock kernels)");
      }
      ++outputs;
      if (k % 500 == 0) {
        reference.reinit();
        integrator.reinit();
      }
    }
    EXPECT_EQ(outputs, 4000);
    EXPECT_GT(reference.stats().steps, 300);  // outputs both within steps and across them
    EXPECT_LT(reference.stats().steps, 2000);
    EXPECT_EQ(integrator.stats().steps, reference.stats().steps);
  }
}

}  // namespace
}  // namespace twomr::sim::kernels
