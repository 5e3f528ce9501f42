# The repository's references: nothing tracked points outside the repository, and every cited
# Markdown file (docs/*.md) exists. Needs only Python and the source tree (git if present).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME docs.links COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs_links_test.py)
  set_tests_properties(docs.links PROPERTIES
    ENVIRONMENT "TWOMR_SOURCE_DIR=${PROJECT_SOURCE_DIR}" LABELS docs TIMEOUT 120)
endif()
