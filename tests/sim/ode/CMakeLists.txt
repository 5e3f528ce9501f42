add_executable(twomr_ode_tests
  cvode_kernels_test.cpp
  integrator_test.cpp)
target_link_libraries(twomr_ode_tests PRIVATE twomr_ode GTest::gtest_main
  SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
# The CVODE kernels are internal to the library; their test reaches the header directly.
target_include_directories(twomr_ode_tests PRIVATE ${PROJECT_SOURCE_DIR}/sim/ode/src)
gtest_discover_tests(twomr_ode_tests DISCOVERY_TIMEOUT 60)
