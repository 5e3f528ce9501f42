# The adapter from simulations to the renderer's tracks (sim/scene), and the picture it gives.
add_executable(twomr_scene_tests
  tracks_test.cpp)
target_link_libraries(twomr_scene_tests PRIVATE twomr_scene GTest::gtest_main)
# The render tests' pixel helpers (render_test_util.hpp), and the shipped scenarios.
target_include_directories(twomr_scene_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/render)
target_compile_definitions(twomr_scene_tests PRIVATE TWOMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(twomr_scene_tests DISCOVERY_TIMEOUT 60)
