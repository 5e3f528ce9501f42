# One suite per source folder; each folder's CMakeLists adds its own executables.
# Extra compile options for the test sources only (not the libraries and programs they test):
# scripts/sanitize.sh passes -O0, since the test code needs no optimisation and the optimiser is
# most of an instrumented build's compile time.
set(TWOMR_TEST_COMPILE_OPTIONS "" CACHE STRING "Extra compile options for the test executables' own sources")
add_compile_options(${TWOMR_TEST_COMPILE_OPTIONS})
foreach(part sim protocol render server clients python docs layout)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
