# twomr_render_tests: every tests/render/*_test.cpp in one GoogleTest executable.
file(GLOB twomr_render_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(twomr_render_test_sources)
  add_executable(twomr_render_tests ${twomr_render_test_sources})
  target_link_libraries(twomr_render_tests PRIVATE twomr_render GTest::gtest_main)
  gtest_discover_tests(twomr_render_tests DISCOVERY_TIMEOUT 60)
endif()
