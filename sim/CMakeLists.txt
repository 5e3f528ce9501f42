# twomr_sim: bond-graph engine, CVODE integrator, TWOMR models, simulations and scenarios.
file(GLOB twomr_sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(twomr_sim ${twomr_sim_sources})
target_include_directories(twomr_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(twomr_sim
  PUBLIC nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense
          Eigen3::Eigen)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/twomr_sim_main.cpp)
  add_executable(twomr-sim tools/twomr_sim_main.cpp)
  # The CLI draws pictures too; the twomr_sim library itself does not depend on render.
  target_link_libraries(twomr-sim PRIVATE twomr_sim twomr_render)
endif()
