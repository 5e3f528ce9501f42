# The in-process Python module `twomr` (docs/python.md): pybind11 bindings of the scenario library
# and the renderer, built into build/python/twomr/ next to the package's Python files, so that
# PYTHONPATH=build/python makes `import twomr` work without installing anything.
#
# The interpreter is Debian's /usr/bin/python3 unless Python3_EXECUTABLE says otherwise: it is the
# one that sees python3-numpy, python3-pybind11 and python3-pytest (a pyenv `python3` earlier on
# PATH does not).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the twomr module is built for")
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
# Found after Python3, pybind11 builds for that interpreter (its "FindPython mode").
find_package(pybind11 2.10 CONFIG REQUIRED)
# tests/python runs pytest with the same interpreter.
set(TWOMR_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "")

# A Python extension is a shared object, so the static libraries it links must be
# position-independent. This only changes how addresses are formed, never the arithmetic: the
# simulated numbers stay bit for bit those of the non-PIC build (tests/python checks the module
# against twomr-sim). The libraries are found by walking the link dependencies, so a library
# added to a layer later is covered without a change here.
function(twomr_python_position_independent target)
  if(NOT TARGET ${target})
    return()
  endif()
  get_target_property(imported ${target} IMPORTED)
  get_property(done GLOBAL PROPERTY TWOMR_PYTHON_PIC_DONE)
  if(imported OR ${target} IN_LIST done)
    return()
  endif()
  set_property(GLOBAL APPEND PROPERTY TWOMR_PYTHON_PIC_DONE ${target})
  get_target_property(type ${target} TYPE)
  get_target_property(dependencies ${target} INTERFACE_LINK_LIBRARIES)
  if(NOT type STREQUAL "INTERFACE_LIBRARY")
    get_target_property(own_dependencies ${target} LINK_LIBRARIES)
    list(APPEND dependencies ${own_dependencies})
  endif()
  if(type STREQUAL "STATIC_LIBRARY" OR type STREQUAL "OBJECT_LIBRARY")
    set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
  foreach(dependency IN LISTS dependencies)
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" dependency "${dependency}")
    twomr_python_position_independent(${dependency})
  endforeach()
endfunction()

# NO_EXTRAS: no link-time optimisation of the bindings (the work is in the libraries).
pybind11_add_module(twomr_python MODULE NO_EXTRAS src/module.cpp src/convert.cpp src/observed.cpp)
set_target_properties(twomr_python PROPERTIES
  OUTPUT_NAME _twomr
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/twomr)
target_include_directories(twomr_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_python PRIVATE twomr_protocol twomr_scene)
twomr_python_position_independent(twomr_protocol)
twomr_python_position_independent(twomr_render)
target_compile_definitions(twomr_python PRIVATE TWOMR_VERSION="${PROJECT_VERSION}")

# The pure-Python part of the package, copied next to the extension (configure_file re-runs
# CMake when one of them changes, so the build tree never holds a stale copy).
set(twomr_python_files __init__.py _errors.py sweep/__init__.py sweep/__main__.py)
foreach(file ${twomr_python_files})
  configure_file(twomr/${file} ${CMAKE_CURRENT_BINARY_DIR}/twomr/${file} COPYONLY)
endforeach()

# Install: into the interpreter's site directory under CMAKE_INSTALL_PREFIX (on Debian
# lib/python3.X/dist-packages, which /usr/bin/python3 searches under /usr/local).
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c
    "import sysconfig; s = sysconfig.get_default_scheme(); s = s if s == 'posix_local' else 'posix_prefix'; p = sysconfig.get_path('platlib', s, vars={'base': '/B', 'platbase': '/B'}); print(p[len('/B/local/' if s == 'posix_local' else '/B/'):])"
  OUTPUT_VARIABLE twomr_python_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(TWOMR_PYTHON_INSTALL_DIR "${twomr_python_site}" CACHE STRING
    "Where `cmake --install` puts the twomr package, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS twomr_python LIBRARY DESTINATION ${TWOMR_PYTHON_INSTALL_DIR}/twomr COMPONENT python)
foreach(file ${twomr_python_files})
  get_filename_component(folder ${file} DIRECTORY)
  install(FILES twomr/${file} DESTINATION ${TWOMR_PYTHON_INSTALL_DIR}/twomr/${folder} COMPONENT python)
endforeach()
