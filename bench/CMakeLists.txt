# Benchmarks are added by the parts they measure (bench_*.cpp); see docs/performance.md.
file(GLOB bench_cmake_parts ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part ${bench_cmake_parts})
  include(${part})
endforeach()
