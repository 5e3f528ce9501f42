# bench_render: time per 800 x 800 picture (16 robots x 1000 samples) by stage, and the PNG
# compression level / filter sweep behind PngOptions' default (docs/rendering.md).
add_executable(bench_render ${CMAKE_CURRENT_SOURCE_DIR}/bench_render.cpp)
target_link_libraries(bench_render PRIVATE twomr_render benchmark::benchmark)
