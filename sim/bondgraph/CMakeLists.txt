# twomr_bondgraph: the bond-graph engine. A BondGraph is built (C++ API or JSON exchange format),
# given causality, compiled into a plan shared by all its instances, and run as an OdeSystem.
add_library(twomr_bondgraph
  src/bond_graph.cpp
  src/bond_graph_causality.cpp
  src/bond_graph_json.cpp
  src/plan_compile.cpp
  src/plan_schedule.cpp
  src/plan_fold.cpp
  src/plan_lower.cpp
  src/plan_interpret.cpp
  src/plan_instance.cpp
  src/plan_eliminate.cpp
  src/plan_dae.cpp)
target_include_directories(twomr_bondgraph PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_bondgraph PUBLIC twomr_core twomr_ode nlohmann_json::nlohmann_json Threads::Threads)
