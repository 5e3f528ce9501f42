# Server load client (docs/performance.md "Server"): plain sockets, no library of ours, so that it
# measures twomr-server from the outside. Driven by scripts/bench-server.sh.
add_executable(bench_server_load bench_server_load.cpp)
target_link_libraries(bench_server_load PRIVATE Threads::Threads)
