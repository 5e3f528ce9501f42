add_executable(twomr_scenario_tests
  contact_events_test.cpp
  contact_simulation_test.cpp
  control_test.cpp
  json_test.cpp
  sim_log_test.cpp
  simulation_test.cpp
  thread_pool_test.cpp)
target_link_libraries(twomr_scenario_tests PRIVATE twomr_scenario GTest::gtest_main)
target_compile_definitions(twomr_scenario_tests PRIVATE TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(twomr_scenario_tests DISCOVERY_TIMEOUT 60)

# Any bond graph run from a spec: closed forms on each path, the sample clock, the refusals.
add_executable(twomr_bond_graph_run_tests bond_graph_run_test.cpp)
target_link_libraries(twomr_bond_graph_run_tests PRIVATE twomr_scenario GTest::gtest_main)
gtest_discover_tests(twomr_bond_graph_run_tests DISCOVERY_TIMEOUT 60)
