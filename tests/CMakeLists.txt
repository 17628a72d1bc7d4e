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
  if(name MATCHES "^(apply_gltf_output|solver_demo_rig|client_three)_test$")  # they look for node modules
    target_compile_definitions(${name} PRIVATE ${BVHFIT_TEST_PATHS})
  endif()
  if(assimp_FOUND AND name MATCHES "^(apply_gltf|client_three|rig_assimp)")
    target_link_libraries(${name} PRIVATE assimp::assimp)
    target_compile_definitions(${name} PRIVATE BVHFIT_HAVE_ASSIMP=1)
  endif()
  add_dependencies(${name} bvhfit)
  add_dependencies(bvhfit_tests ${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endforeach()
