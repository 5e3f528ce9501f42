// The state sizes of the TWOMR models get CVODE kernels of a fixed length (cvode_kernels.hpp).
#include "twomr/ode/cvode_kernels.hpp"
#include "twomr/robot/robot.hpp"

namespace twomr::sim {

const CvodeKernels& robot_cvode_kernels() {
  // Torque drive 11 states, voltage drive 14 (each with its two energy states), in both model kinds.
  static const CvodeKernels kernels = fixed_size_cvode_kernels<11, 14>();
  return kernels;
}

}  // namespace twomr::sim
