# twomr_ode: ODE systems and their integration with CVODE (BDF, dense direct solver, dense output);
# DAE systems and their integration with IDA (BDF, dense direct solver, consistent initial values).
add_library(twomr_ode
  src/cvode_kernels.cpp
  src/integrator.cpp
  src/ida_integrator.cpp)
target_include_directories(twomr_ode PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_ode
  PUBLIC twomr_core
  PRIVATE SUNDIALS::cvode SUNDIALS::ida SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)

# For the sources that instantiate fixed-size CVODE kernels (fixed_size_cvode_kernels<N...>() in
# twomr/ode/cvode_kernels.hpp) for the state sizes of their models: only they include that header,
# since it brings SUNDIALS' headers, which the rest of twomr never sees.
add_library(twomr_ode_fixed_size_kernels INTERFACE)
target_link_libraries(twomr_ode_fixed_size_kernels INTERFACE twomr_ode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense)
