add_executable(twomr_server_tests
  concurrency_test.cpp
  control_test.cpp
  errors_test.cpp
  lifecycle_test.cpp
  limits_test.cpp
  methods_test.cpp
  process_test.cpp
  render_test.cpp
  robustness_test.cpp
  timing_test.cpp)
target_link_libraries(twomr_server_tests PRIVATE twomr_server twomr_scenario twomr_render GTest::gtest_main)
target_include_directories(twomr_server_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(twomr_server_tests PRIVATE
  TWOMR_SERVER_EXE="$<TARGET_FILE:twomr-server>" TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(twomr_server_tests twomr-server)
# The suite drives real sockets and real integrations; each test still takes seconds at most.
gtest_discover_tests(twomr_server_tests TEST_PREFIX server. DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 120 LABELS server)
