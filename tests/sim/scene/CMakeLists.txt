# The adapter from simulations to the renderer's tracks (sim/scene), and the picture it gives.
add_executable(twomr_scene_tests
  tracks_test.cpp)
target_link_libraries(twomr_scene_tests PRIVATE twomr_scene GTest::gtest_main)
gtest_discover_tests(twomr_scene_tests DISCOVERY_TIMEOUT 60)
