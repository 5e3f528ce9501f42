# twomr_scenario: simulations of many robots on one clock (samples, commands, thread pool) and the
# scenario files that describe them.
add_library(twomr_scenario
  src/json.cpp
  src/sample_window.cpp
  src/simulation.cpp
  src/thread_pool.cpp)
target_include_directories(twomr_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                          PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_scenario PUBLIC twomr_robot nlohmann_json::nlohmann_json Threads::Threads)
