# twomr_clients: the C++ JSON-RPC connection, base64 and argument parsing behind twomr-client.
# The Python client (python/twomr_client.py) needs no build; its tests live in tests/clients/.
add_library(twomr_clients STATIC
  cpp/src/base64.cpp
  cpp/src/command_line.cpp
  cpp/src/rpc_connection.cpp)
target_include_directories(twomr_clients PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(twomr_clients PUBLIC nlohmann_json::nlohmann_json)

add_executable(twomr-client cpp/src/main.cpp)
target_link_libraries(twomr-client PRIVATE twomr_clients)
