# One GoogleTest executable per tests/*_test.cpp, each registered with ctest.
include(GoogleTest)
file(GLOB BVHFIT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
find_package(assimp QUIET)  # glTF outputs are loaded back with Assimp (tests/apply_gltf_*)
get_filename_component(BVHFIT_SHARED_DATASETS "${PROJECT_SOURCE_DIR}/../shared/datasets" ABSOLUTE)
# The shared helpers (tests/test_util.h), compiled once for every test.
add_library(bvhfit_test_util STATIC ${CMAKE_CURRENT_SOURCE_DIR}/test_util.cpp)
target_link_libraries(bvhfit_test_util PUBLIC bvhfit_app GTest::gtest fmt::fmt)
# Paths only where they are used, so the other test objects do not depend on where the
# tree sits (ccache hits across clones).
set(BVHFIT_TEST_PATHS
  BVHFIT_SHARED_DATASETS="${BVHFIT_SHARED_DATASETS}"
  BVHFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BVHFIT_CLI="$<TARGET_FILE:bvhfit>"
  BVHFIT_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_compile_definitions(bvhfit_test_util PRIVATE ${BVHFIT_TEST_PATHS})
# Every test binary and the CLI they run, in one target: `--target bvhfit_tests` builds
# them in one make run (in parallel), as the sanitizer step of .ci/run does.
add_custom_target(bvhfit_tests)
add_dependencies(bvhfit_tests bvhfit)
foreach(source ${BVHFIT_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE bvhfit_test_util bvhfit_app GTest::gtest GTest::gtest_main GTest::gmock
    fmt::fmt nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF)
  if(name MATCHES "^(apply_gltf_output|solver_demo_rig|client_three|client_vrma|vrma_output|install)_test$")  # node modules; the build tree
    target_compile_definitions(${name} PRIVATE ${BVHFIT_TEST_PATHS})
  endif()
  # Tests that decode pictures (tests/render_test_util.h) link Cairo and giflib themselves:
  # bvhfit's libraries no longer do (they are in the module libbvhfit_draw.so).
  file(READ ${source} test_text)
  if(test_text MATCHES "render_test_util\\.h|<cairo")
    target_link_libraries(${name} PRIVATE PkgConfig::CAIRO GIF::GIF)
  endif()
  # Tests of the cost functors and Ceres' quaternions link Ceres themselves (libbvhfit_ceres.so has it).
  if(test_text MATCHES "solver/cost_functors\\.h|solver/ceres_quat\\.h|<ceres/")
    target_link_libraries(${name} PRIVATE Ceres::ceres)
  endif()
  if(assimp_FOUND AND name MATCHES "^(apply_gltf|client_three|rig_assimp)")
    target_link_libraries(${name} PRIVATE assimp::assimp)
    target_compile_definitions(${name} PRIVATE BVHFIT_HAVE_ASSIMP=1)
  endif()
  add_dependencies(${name} bvhfit bvhfit_modules)
  if(name MATCHES "^(client_vrma|vrma_output)_test$" AND TARGET bvhfit-gen)  # they make avatars with bvhfit-gen vrm
    add_dependencies(${name} bvhfit-gen)
  endif()
  add_dependencies(bvhfit_tests ${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endforeach()

# The Python module's pytest suite (tests/python/), with the interpreter the module was
# built for. Without the module or pytest the test is reported as skipped, with the reason.
set(BVHFIT_PYTEST_ENV "BVHFIT_SHARED_DATASETS=${BVHFIT_SHARED_DATASETS}" "BVHFIT_CLI=$<TARGET_FILE:bvhfit>"
  "PYTHONPATH=${BVHFIT_PYTHON_DIR}" "PYTHONDONTWRITEBYTECODE=1")
if(BVHFIT_PYTHON_MODULE)
  execute_process(COMMAND ${BVHFIT_PYTHON_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE pytest_missing
    OUTPUT_QUIET ERROR_QUIET)
endif()
if(BVHFIT_PYTHON_MODULE AND NOT pytest_missing)
  add_test(NAME python_pytest COMMAND ${BVHFIT_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_pytest PROPERTIES ENVIRONMENT "${BVHFIT_PYTEST_ENV}" TIMEOUT 600)
  add_dependencies(bvhfit_tests bvhfit_python)
else()
  if(BVHFIT_PYTHON_SKIP_REASON)
    set(reason "${BVHFIT_PYTHON_SKIP_REASON}")
  elseif(NOT BVHFIT_PYTHON_MODULE)
    set(reason "the Python module was not built (Python 3 development files or pybind11 missing)")
  else()
    set(reason "${BVHFIT_PYTHON_EXECUTABLE} cannot import pytest and numpy (Debian: python3-pytest python3-numpy)")
  endif()
  add_test(NAME python_pytest COMMAND ${CMAKE_COMMAND} -E echo "python_pytest skipped: ${reason}")
  set_tests_properties(python_pytest PROPERTIES SKIP_REGULAR_EXPRESSION "python_pytest skipped")
endif()
