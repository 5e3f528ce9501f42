add_executable(twomr_render_tests
  osmesa_loading_test.cpp
  png_test.cpp
  renderer_test.cpp
  scene_test.cpp)
# osmesa_loading_test.cpp reaches the library loader (render/src/osmesa_library.hpp) and asks
# the dynamic loader whether libOSMesa is mapped.
target_include_directories(twomr_render_tests PRIVATE ${PROJECT_SOURCE_DIR}/render/src)
target_link_libraries(twomr_render_tests PRIVATE twomr_render GTest::gtest_main ${CMAKE_DL_LIBS})
gtest_discover_tests(twomr_render_tests DISCOVERY_TIMEOUT 60)
