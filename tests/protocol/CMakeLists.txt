file(GLOB twomr_protocol_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(twomr_protocol_tests ${twomr_protocol_test_sources})
target_link_libraries(twomr_protocol_tests PRIVATE twomr_protocol GTest::gtest_main)
gtest_discover_tests(twomr_protocol_tests DISCOVERY_TIMEOUT 60)
