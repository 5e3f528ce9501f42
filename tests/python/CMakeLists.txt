# pytest suites of the Python module (python/), run with the interpreter it was built for:
#   python.module   run_scenario against `twomr-sim run` bit for bit, the Simulation API, pictures
#   python.threads  two threads stepping two simulations; the GIL released while one integrates
#   python.errors   bad input and solver failures raise the documented exceptions
#   python.install  `cmake --install` of the package, imported from the install tree
#   python.example  python/examples/paper_experiments.py (docs/python.md), its figures and numbers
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
foreach(suite module threads errors install example)
  add_test(NAME python.${suite}
    COMMAND ${TWOMR_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
            ${CMAKE_CURRENT_SOURCE_DIR}/test_${suite}.py)
  set_tests_properties(python.${suite} PROPERTIES
    ENVIRONMENT "${twomr_python_test_env}" TIMEOUT 120 LABELS python)
endforeach()
