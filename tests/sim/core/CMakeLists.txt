add_executable(twomr_core_tests
  format_test.cpp
  json_reader_test.cpp)
target_link_libraries(twomr_core_tests PRIVATE twomr_core GTest::gtest_main)
gtest_discover_tests(twomr_core_tests DISCOVERY_TIMEOUT 60)
