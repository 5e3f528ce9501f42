# twomr_protocol: NDJSON framing, JSON-RPC 2.0 envelopes, typed requests and results. No I/O.
add_library(twomr_protocol
  src/bondgraph_requests.cpp
  src/errors.cpp
  src/framing.cpp
  src/jsonrpc.cpp
  src/requests.cpp
  src/results.cpp)
target_include_directories(twomr_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(twomr_protocol PUBLIC twomr_scenario nlohmann_json::nlohmann_json)
if(TWOMR_FUZZ)
  # Coverage feedback for tests/protocol's libFuzzer target reaches into the library.
  target_compile_options(twomr_protocol PRIVATE -fsanitize=fuzzer-no-link)
endif()
