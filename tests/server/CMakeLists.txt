add_executable(twomr_server_tests
  bondgraph_test.cpp
  concurrency_test.cpp
  control_test.cpp
  durability_test.cpp
  errors_test.cpp
  lifecycle_test.cpp
  limits_test.cpp
  methods_test.cpp
  process_test.cpp
  render_test.cpp
  robustness_test.cpp
  timing_test.cpp
  window_test.cpp)
target_link_libraries(twomr_server_tests PRIVATE twomr_server twomr_scenario twomr_render twomr_scene GTest::gtest_main)
# render_test.cpp checks pictures with the render tests' pixel helpers (tests/render).
target_include_directories(twomr_server_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/render)
target_compile_definitions(twomr_server_tests PRIVATE
  TWOMR_SERVER_EXE="$<TARGET_FILE:twomr-server>" TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(twomr_server_tests twomr-server)
# The suite drives real sockets and real integrations; each test still takes seconds at most.
gtest_discover_tests(twomr_server_tests TEST_PREFIX server. DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 120 LABELS server)

# The server as a process with a state directory: SIGKILL at random moments (a few kills, seconds),
# and twomr-sim replay --verify on its logs.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME server.durability_process
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/durability_process_test.py)
  set_tests_properties(server.durability_process PROPERTIES
    ENVIRONMENT "TWOMR_SERVER=$<TARGET_FILE:twomr-server>;TWOMR_SIM=$<TARGET_FILE:twomr-sim>;PYTHONDONTWRITEBYTECODE=1"
    TIMEOUT 120
    LABELS server)
endif()
