# The Python module `bvhfit` (pybind11 + numpy) over the public API, include/bvhfit/bvhfit.h.
# Built into build/python/ when Python 3 (with its development files) and pybind11 are
# found; tests/python/ is run from ctest with that interpreter.
#
# Debian's python3-pybind11, python3-numpy and python3-pytest belong to /usr/bin/python3; a
# pyenv or venv `python3` earlier on PATH may lack them, so the system one is taken when it
# exists (override with -DPython3_EXECUTABLE=...).
# Under ASan the module would need the ASan runtime preloaded into the interpreter (it must
# come first), so the sanitized tree does not build it; the normal tree tests it.
if(BVHFIT_SANITIZE)
  message(STATUS "bvhfit: the Python module is not built under BVHFIT_SANITIZE")
  set(BVHFIT_PYTHON_MODULE OFF CACHE INTERNAL "")
  set(BVHFIT_PYTHON_SKIP_REASON "the Python module is not built in a sanitizer tree (ASan would have to be preloaded into python)" CACHE INTERNAL "")
  return()
endif()
set(BVHFIT_PYTHON_SKIP_REASON "" CACHE INTERNAL "")
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "bvhfit: the Python module is not built: Python 3 development files or pybind11 not found "
                 "(Debian: python3-dev pybind11-dev python3-pybind11)")
  set(BVHFIT_PYTHON_MODULE OFF CACHE INTERNAL "")
  return()
endif()
set(BVHFIT_PYTHON_MODULE ON CACHE INTERNAL "")
set(BVHFIT_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "")
set(BVHFIT_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "")
# pybind11 only in this translation unit.
pybind11_add_module(bvhfit_python MODULE bvhfit_module.cpp)
target_link_libraries(bvhfit_python PRIVATE bvhfit_lib)
add_dependencies(bvhfit_python bvhfit_modules)  # found from build/python in ../lib (src/module.h)
set_target_properties(bvhfit_python PROPERTIES OUTPUT_NAME bvhfit LIBRARY_OUTPUT_DIRECTORY ${BVHFIT_PYTHON_DIR})
