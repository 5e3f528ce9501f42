# twomr_server: sockets, sessions, strands, the simulation registry, scheduling (no physics).
file(GLOB twomr_server_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(twomr_server ${twomr_server_sources})
target_include_directories(twomr_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_server PUBLIC twomr_protocol twomr_sim Boost::headers Threads::Threads
                                   PRIVATE twomr_render)
target_compile_definitions(twomr_server PRIVATE TWOMR_VERSION="${PROJECT_VERSION}")

add_executable(twomr-server app/main.cpp)
target_link_libraries(twomr-server PRIVATE twomr_server)
