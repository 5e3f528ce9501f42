add_executable(twomr_bondgraph_tests
  bond_graph_api_test.cpp
  bond_graph_causality_test.cpp
  bond_graph_contact_law_test.cpp
  bond_graph_custom_law_test.cpp
  bond_graph_dae_test.cpp
  bond_graph_elimination_test.cpp
  bond_graph_jacobian_test.cpp
  bond_graph_json_test.cpp
  bond_graph_linear_test.cpp
  bond_graph_plan_test.cpp
  bond_graph_power_test.cpp)
target_link_libraries(twomr_bondgraph_tests PRIVATE twomr_bondgraph GTest::gtest_main)
target_compile_definitions(twomr_bondgraph_tests PRIVATE TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(twomr_bondgraph_tests DISCOVERY_TIMEOUT 60)
