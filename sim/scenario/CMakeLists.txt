# twomr_scenario: simulations of many robots on one clock (samples, commands, thread pool), the
# scenario files that describe them, and their logs (records, state hashes, snapshots, replay).
add_library(twomr_scenario
  src/json.cpp
  src/sha256.cpp
  src/sim_log.cpp
  src/simulation.cpp
  src/thread_pool.cpp)
target_include_directories(twomr_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                          PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_scenario PUBLIC twomr_robot nlohmann_json::nlohmann_json Threads::Threads)
# A log names the build that wrote it; another build's is refused (sim_log.hpp).
set_source_files_properties(src/sim_log.cpp PROPERTIES COMPILE_DEFINITIONS TWOMR_VERSION="${PROJECT_VERSION}")
