add_executable(twomr_ode_tests
  cvode_kernels_test.cpp
  integrator_test.cpp
  ida_integrator_test.cpp)
# The kernels' test compares them with SUNDIALS' own routines, so it links SUNDIALS itself.
target_link_libraries(twomr_ode_tests PRIVATE twomr_ode twomr_ode_fixed_size_kernels GTest::gtest_main
  SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
gtest_discover_tests(twomr_ode_tests DISCOVERY_TIMEOUT 60)
