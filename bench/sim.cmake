# Simulation-core benchmarks (docs/performance.md): right-hand side, the circle experiment, many
# robots. Run them through scripts/bench-sim.sh, which also runs the SciPy baseline.
foreach(name rhs circle many_robots unfolded contact)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_${name}.cpp)
    add_executable(bench_${name} bench_${name}.cpp)
    target_link_libraries(bench_${name} PRIVATE twomr_scenario benchmark::benchmark)
  endif()
endforeach()
