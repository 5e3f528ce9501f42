# twomr_server: sockets, sessions, strands, the simulation registry, scheduling (no physics).
add_library(twomr_server
  src/bondgraph_method.cpp
  src/clock.cpp
  src/config.cpp
  src/connections.cpp
  src/core.cpp
  src/creation.cpp
  src/durability.cpp
  src/log_file.cpp
  src/memory_budget.cpp
  src/method_table.cpp
  src/outbox.cpp
  src/pictures.cpp
  src/pieces.cpp
  src/registry.cpp
  src/reply.cpp
  src/rpc_errors.cpp
  src/run_pacer.cpp
  src/server.cpp
  src/session.cpp
  src/sim_actor.cpp
  src/sim_methods.cpp
  src/subscriptions.cpp)
target_include_directories(twomr_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_server PUBLIC twomr_protocol twomr_scenario Boost::headers Threads::Threads
                                   PRIVATE twomr_scene)
target_compile_definitions(twomr_server PRIVATE TWOMR_VERSION="${PROJECT_VERSION}")

add_executable(twomr-server app/main.cpp)
target_link_libraries(twomr-server PRIVATE twomr_server)
