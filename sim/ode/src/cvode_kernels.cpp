// The parts of the fixed-size CVODE kernels that do not depend on the size, and the registry of
// sizes; see cvode_kernels.hpp for why.
#include "twomr/ode/cvode_kernels.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace twomr::sim {
namespace kernels {
namespace {

SUNLinearSolver_Type lu_type(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID lu_id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int lu_initialize(SUNLinearSolver s) {
  state_of(s).last_flag = 0;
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

DenseLuState& state_of(SUNLinearSolver s) { return *static_cast<DenseLuState*>(s->content); }

void lu_permutation(const sunindextype* pivots, sunindextype n, sunindextype* permutation) {
  for (sunindextype i = 0; i < n; ++i) permutation[i] = i;
  for (sunindextype k = 0; k < n; ++k) std::swap(permutation[k], permutation[pivots[k]]);
}

SUNLinearSolver make_lu_solver_shell(SUNContext context, DenseLuState& state, sunindextype n) {
  state.pivots.assign(static_cast<std::size_t>(n), 0);  // before the C object: may throw
  state.permutation.assign(static_cast<std::size_t>(n), 0);
  state.last_flag = 0;
  SUNLinearSolver s = SUNLinSolNewEmpty(context);
  if (s == nullptr) return nullptr;
  s->content = &state;
  s->ops->gettype = &lu_type;
  s->ops->getid = &lu_id;
  s->ops->initialize = &lu_initialize;
  s->ops->lastflag = &lu_last_flag;
  s->ops->free = &lu_free;
  return s;
}

}  // namespace kernels

CvodeKernels::CvodeKernels(std::vector<const kernels::FixedSizeKernels*> sizes) : sizes_(std::move(sizes)) {
  for (std::size_t i = 0; i < sizes_.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (sizes_[i]->size == sizes_[j]->size) {
        throw std::invalid_argument("CvodeKernels: state size " + std::to_string(sizes_[i]->size) + " given twice");
      }
    }
  }
}

const kernels::FixedSizeKernels* CvodeKernels::for_size(std::size_t state_size) const {
  const auto found = std::find_if(sizes_.begin(), sizes_.end(), [&](const kernels::FixedSizeKernels* k) {
    return static_cast<std::size_t>(k->size) == state_size;
  });
  return found == sizes_.end() ? nullptr : *found;
}

}  // namespace twomr::sim
