# Some of these drive a robot through a Simulation, as a user would (the Newton–Euler agreement,
# parameter errors with their full field path), so the suite links the scenario library too.
add_executable(twomr_robot_tests
  bond_graph_probe_test.cpp
  contact_test.cpp
  newton_euler_test.cpp
  robot_params_test.cpp
  robot_plan_sharing_test.cpp
  twomr_agreement_test.cpp
  twomr_energy_test.cpp
  twomr_equations_test.cpp
  twomr_experiments_test.cpp
  twomr_params_test.cpp
  twomr_rolling_test.cpp
  twomr_structure_test.cpp
  twomr_wheel_inertia_test.cpp)
target_link_libraries(twomr_robot_tests PRIVATE twomr_robot twomr_scenario GTest::gtest_main)
target_compile_definitions(twomr_robot_tests PRIVATE TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(twomr_robot_tests DISCOVERY_TIMEOUT 60)
