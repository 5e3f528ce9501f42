# twomr_core: what every layer shares to report bad user input (InputError and its field path).
add_library(twomr_core INTERFACE)
target_include_directories(twomr_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
