add_executable(twomr_render_tests
  png_test.cpp
  renderer_test.cpp)
target_link_libraries(twomr_render_tests PRIVATE twomr_render GTest::gtest_main)
gtest_discover_tests(twomr_render_tests DISCOVERY_TIMEOUT 60)
