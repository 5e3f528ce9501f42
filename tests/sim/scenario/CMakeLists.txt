add_executable(twomr_scenario_tests
  control_test.cpp
  json_test.cpp
  simulation_test.cpp
  thread_pool_test.cpp)
target_link_libraries(twomr_scenario_tests PRIVATE twomr_scenario GTest::gtest_main)
target_compile_definitions(twomr_scenario_tests PRIVATE TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(twomr_scenario_tests DISCOVERY_TIMEOUT 60)
