file(GLOB twomr_sim_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(twomr_sim_test_sources)
  add_executable(twomr_sim_tests ${twomr_sim_test_sources})
  target_link_libraries(twomr_sim_tests PRIVATE twomr_sim GTest::gtest_main
    SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
  # The CVODE kernels are internal to the library; their test reaches the header directly.
  target_include_directories(twomr_sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/sim/src)
  target_compile_definitions(twomr_sim_tests PRIVATE TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(twomr_sim_tests DISCOVERY_TIMEOUT 60)
endif()

# The twomr-sim command line, driven from Python (results, pictures, determinism, errors).
find_package(Python3 COMPONENTS Interpreter)
if(TARGET twomr-sim AND Python3_Interpreter_FOUND)
  add_test(NAME sim.cli COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/twomr_sim_cli_test.py -v)
  set_tests_properties(sim.cli PROPERTIES
    ENVIRONMENT "TWOMR_SIM=$<TARGET_FILE:twomr-sim>;TWOMR_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 300)
endif()
