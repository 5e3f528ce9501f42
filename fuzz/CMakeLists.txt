# libFuzzer targets over the request path that faces the network: NDJSON framing, JSON-RPC
# envelopes and the validation of every method's params (twomr_protocol), down to the construction
# of the simulations the params describe (twomr_sim's own validation). See docs/reliability.md.
#
# Two ways in, both with clang (libFuzzer is clang's):
#  - standalone, as scripts/fuzz.sh does: cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++
#  - from the top level under option TWOMR_FUZZ (add_subdirectory(fuzz)) when the whole build uses clang.
# Standalone, the protocol and sim libraries are compiled again here, instrumented for coverage
# (-fsanitize=fuzzer-no-link) and with ASan + UBSan, so the fuzzer sees inside the code it tests
# whatever flags the rest of the build has.
cmake_minimum_required(VERSION 3.25)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(twomr_fuzz LANGUAGES C CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
  endif()
  find_package(Threads REQUIRED)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
  find_package(nlohmann_json 3.10 REQUIRED)
  get_filename_component(TWOMR_FUZZ_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
else()
  set(TWOMR_FUZZ_ROOT ${PROJECT_SOURCE_DIR})
endif()

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "fuzz/: libFuzzer needs clang (configure with -DCMAKE_CXX_COMPILER=clang++); no fuzz targets")
  return()
endif()

set(twomr_fuzz_flags -Wall -Wextra -Wpedantic -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)

# The libraries under test are the real targets, built here once more with coverage feedback: the
# sim layers the requests reach and protocol (standalone), or the top-level ones (under TWOMR_FUZZ).
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  add_compile_options(${twomr_fuzz_flags} -fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=address,undefined)
  foreach(part sim/core sim/ode sim/bondgraph sim/robot sim/scenario protocol)
    add_subdirectory(${TWOMR_FUZZ_ROOT}/${part} ${CMAKE_CURRENT_BINARY_DIR}/${part})
  endforeach()
endif()
add_executable(fuzz_requests fuzz_requests.cpp)
target_link_libraries(fuzz_requests PRIVATE twomr_protocol)
target_link_options(fuzz_requests PRIVATE ${twomr_fuzz_flags} -fsanitize=fuzzer)
