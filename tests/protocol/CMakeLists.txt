add_executable(twomr_protocol_tests
  framing_test.cpp
  jsonrpc_test.cpp
  requests_test.cpp
  results_test.cpp
  shapes_test.cpp)
target_link_libraries(twomr_protocol_tests PRIVATE twomr_protocol GTest::gtest_main)
gtest_discover_tests(twomr_protocol_tests TEST_PREFIX protocol. DISCOVERY_TIMEOUT 60 PROPERTIES LABELS protocol)

# libFuzzer target (clang): cmake -DTWOMR_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ ..., then
#   build/tests/protocol/twomr_protocol_fuzz -max_total_time=60 tests/protocol/fuzz_corpus
if(TWOMR_FUZZ)
  add_executable(twomr_protocol_fuzz fuzz_protocol.cpp)
  target_compile_options(twomr_protocol_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(twomr_protocol_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(twomr_protocol_fuzz PRIVATE twomr_protocol)
endif()
