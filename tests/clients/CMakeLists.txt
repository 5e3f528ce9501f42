# Client tests.
#   twomr_clients_tests       GoogleTest, no server: base64 and the command line of twomr-client.
#   twomr_clients_live_tests  GoogleTest, RpcConnection against the real twomr-server.
#   clients.python_client     unittest of clients/python/twomr_client.py against the real server.
#   clients.cpp_client        unittest driving the twomr-client executable against the server.
#   clients.paper_experiments runs clients/python/examples/paper_experiments.py, checks its output.
# The live tests exist only once server/ defines twomr-server; each starts its own server on
# port 0 and reads the port from its ready line, so they run in parallel without clashing.
add_executable(twomr_clients_tests base64_test.cpp command_line_test.cpp)
target_link_libraries(twomr_clients_tests PRIVATE twomr_clients GTest::gtest_main)
gtest_discover_tests(twomr_clients_tests TEST_PREFIX clients. DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS clients)

if(NOT TARGET twomr-server)
  message(STATUS "twomr clients: no twomr-server target yet, live client tests not registered")
  return()
endif()

add_executable(twomr_clients_live_tests rpc_connection_test.cpp)
target_link_libraries(twomr_clients_live_tests PRIVATE twomr_clients GTest::gtest_main)
target_compile_definitions(twomr_clients_live_tests
  PRIVATE TWOMR_SERVER_PATH="$<TARGET_FILE:twomr-server>")
# The tests start the server binary: building them builds it.
add_dependencies(twomr_clients_live_tests twomr-server)
gtest_discover_tests(twomr_clients_live_tests TEST_PREFIX clients.live. DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 120 LABELS clients)

find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(STATUS "twomr clients: no Python 3 interpreter, Python client tests not registered")
  return()
endif()

set(twomr_clients_test_env
  "TWOMR_SERVER=$<TARGET_FILE:twomr-server>"
  "TWOMR_CLIENT=$<TARGET_FILE:twomr-client>"
  "PYTHONDONTWRITEBYTECODE=1")
foreach(test_name python_client cpp_client paper_experiments)
  add_test(NAME clients.${test_name}
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/${test_name}_test.py)
  set_tests_properties(clients.${test_name} PROPERTIES
    ENVIRONMENT "${twomr_clients_test_env}"
    TIMEOUT 300
    LABELS clients)
endforeach()
