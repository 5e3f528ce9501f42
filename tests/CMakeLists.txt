# One suite per source folder; each folder's CMakeLists adds its own executables.
foreach(part sim protocol render server clients)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
