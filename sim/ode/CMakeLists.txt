# twomr_ode: ODE systems and their integration with CVODE (BDF, dense direct solver, dense output).
add_library(twomr_ode
  src/cvode_kernels.cpp
  src/integrator.cpp)
target_include_directories(twomr_ode PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_ode
  PUBLIC twomr_core
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense)
