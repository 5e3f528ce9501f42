# twomr_scenario: simulations of many robots on one clock (samples, commands, thread pool), the
# scenario files that describe them, their logs (records, state hashes, snapshots, replay), and any
# bond graph run from a spec (bond_graph_run.hpp).
add_library(twomr_scenario
  src/bond_graph_run.cpp
  src/contact_islands.cpp
  src/contact_times.cpp
  src/json.cpp
  src/sample_window.cpp
  src/sha256.cpp
  src/sim_log.cpp
  src/simulation.cpp
  src/thread_pool.cpp)
target_include_directories(twomr_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                          PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_scenario PUBLIC twomr_robot nlohmann_json::nlohmann_json Threads::Threads)
# A log names the build that wrote it; another build's is refused (sim_log.hpp).
set_source_files_properties(src/sim_log.cpp PROPERTIES COMPILE_DEFINITIONS TWOMR_VERSION="${PROJECT_VERSION}")
