# pytest suites of the Python module (python/), run with the interpreter it was built for:
#   python.module   run_scenario against `twomr-sim run` bit for bit, the Simulation API, pictures
#   python.threads  two threads stepping two simulations; the GIL released while one integrates
#   python.errors   bad input and solver failures raise the documented exceptions
#   python.install  `cmake --install` of the package, imported from the install tree
#   python.example  python/examples/paper_experiments.py (docs/python.md), its figures and numbers
#   python.bondgraph  bondgraph_simulate against `twomr-sim bondgraph run` bit for bit, its errors
#   python.durability snapshot(), from_snapshot() and fork(t): the same bits as the original, and
#                     a snapshot twomr-sim replay verifies
if(NOT TARGET twomr_python)
  return()
endif()
execute_process(COMMAND ${TWOMR_PYTHON_EXECUTABLE} -c "import pytest, numpy"
                RESULT_VARIABLE twomr_pytest_missing OUTPUT_QUIET ERROR_QUIET)
if(twomr_pytest_missing)
  message(STATUS "twomr python: ${TWOMR_PYTHON_EXECUTABLE} has no pytest or numpy, Python module tests not registered")
  return()
endif()

set(twomr_python_test_env
  "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
  "TWOMR_SIM=$<TARGET_FILE:twomr-sim>"
  "TWOMR_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "TWOMR_BUILD_DIR=${PROJECT_BINARY_DIR}"
  "TWOMR_CMAKE=${CMAKE_COMMAND}"
  "MPLBACKEND=Agg"
  "PYTHONDONTWRITEBYTECODE=1")
if(TWOMR_SANITIZE)
  # The interpreter is not instrumented, so the ASan runtime has to be loaded before everything
  # else for the instrumented module to load at all, and libstdc++ with it: ASan looks up the
  # __cxa_throw it intercepts when it starts, and Python itself does not link libstdc++. Leak
  # checking stays off for these tests only: the interpreter keeps its own objects alive at exit
  # by design, which LeakSanitizer would report as leaks that are not the module's.
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE twomr_asan_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so
                  OUTPUT_VARIABLE twomr_cxx_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND twomr_python_test_env
    "LD_PRELOAD=${twomr_asan_runtime}:${twomr_cxx_runtime}"
    "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1")
endif()
foreach(suite module threads errors install example sweep state_columns bondgraph durability)
  add_test(NAME python.${suite}
    COMMAND ${TWOMR_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
            ${CMAKE_CURRENT_SOURCE_DIR}/test_${suite}.py)
  set_tests_properties(python.${suite} PROPERTIES
    ENVIRONMENT "${twomr_python_test_env}" TIMEOUT 300 LABELS python)
endforeach()
# The timeouts only catch a hang: python.module takes about 60 s alone and twice that at a load
# of 20 (it timed out at 120 s there).
# python.sweep starts Dask processes (a scheduler, workers, a LocalCluster), slow to import on a
# loaded machine and slower under the sanitizer.
set_tests_properties(python.sweep PROPERTIES TIMEOUT 400)
# python.module runs every scenario of scenarios/ three ways; under the sanitizer the arena swarm
# alone is about 40 CPU s of it, beyond 120 s of wall time on a loaded machine.
set_tests_properties(python.module PROPERTIES TIMEOUT 400)
