# The twomr-sim command line, driven from Python (results, pictures, determinism, errors).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME sim.cli COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/twomr_sim_cli_test.py -v)
  set_tests_properties(sim.cli PROPERTIES
    ENVIRONMENT "TWOMR_SIM=$<TARGET_FILE:twomr-sim>;TWOMR_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 300)
endif()
# --out RESULT.h5 read back with h5py (Debian python3-h5py, installed by scripts/deps.sh).
if(Python3_Interpreter_FOUND)
  add_test(NAME sim.cli.hdf5 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/twomr_sim_hdf5_test.py -v)
  set_tests_properties(sim.cli.hdf5 PROPERTIES
    ENVIRONMENT "TWOMR_SIM=$<TARGET_FILE:twomr-sim>;TWOMR_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 300)
endif()
