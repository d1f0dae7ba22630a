# The Python module `stamo` (docs/python.md), for the system python3 by default.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "python3 the stamo module is built for")
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG QUIET)
option(STAMO_BUILD_PYTHON "Build the Python module (needs pybind11)" ${pybind11_FOUND})
if(NOT STAMO_BUILD_PYTHON)
  return()
endif()
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "STAMO_BUILD_PYTHON=ON but pybind11 was not found (Debian: pybind11-dev)")
endif()

pybind11_add_module(stamo_python stamo_module.cc)
target_link_libraries(stamo_python PRIVATE stamo_planner stamo_service opencv_imgcodecs opencv_imgproc)
set_target_properties(stamo_python PROPERTIES OUTPUT_NAME stamo
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
stamo_warnings(stamo_python)

if(STAMO_BUILD_TESTS)
  enable_testing()  # this folder is added before the top-level enable_testing()
  add_test(NAME Python.pytest
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.pytest PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;STAMO_BIN=$<TARGET_FILE:stamo>;STAMO_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    LABELS "python;integration" TIMEOUT 300 RUN_SERIAL TRUE)
endif()
