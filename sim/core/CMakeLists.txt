# twomr_core: what every layer shares to take user input: InputError and its field path, the one
# reader of user JSON (field paths, hints for unknown keys) and the one number formatter.
add_library(twomr_core
  src/format.cpp
  src/json_reader.cpp)
target_include_directories(twomr_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(twomr_core PUBLIC nlohmann_json::nlohmann_json)
