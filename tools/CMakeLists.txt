# Thin mains over the libraries. CLI11 lives only in the CLI's translation units,
# which share one precompiled header.
# render/*.cpp: scenes and pictures; the drawing itself (render/draw/, Cairo) is a module.
file(GLOB BVHFIT_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/render/*.cpp)
add_library(bvhfit_render STATIC ${BVHFIT_RENDER_SOURCES})
target_link_libraries(bvhfit_render PUBLIC bvhfit_core bvhfit_cfg PRIVATE fmt::fmt TinyGLTF::TinyGLTF)

# The modules (src/module.h): Assimp (rigs and .dae/.fbx output), Cairo/giflib (PNG/GIF)
# and Ceres (the solve) live in shared objects the executables dlopen() on first use, so a command that needs
# none never maps them or their X11/fontconfig/draco/SuiteSparse/LAPACK/... dependencies. Each links its
# own copy of the static libraries it calls, kept private (--exclude-libs), and exports
# only its extern "C" factories. Built into build/lib, which src/module.cpp finds from
# build/bin (executables, tests) and build/python (the Python module).
set(BVHFIT_MODULE_OUTPUT_DIR ${CMAKE_BINARY_DIR}/lib)
find_package(assimp REQUIRED)
add_library(bvhfit_assimp MODULE ${PROJECT_SOURCE_DIR}/src/assimp/rig_assimp_import.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/app/assimp/output_assimp_export.cpp ${CMAKE_CURRENT_SOURCE_DIR}/app/assimp/assimp_module.cpp)
target_link_libraries(bvhfit_assimp PRIVATE bvhfit_cfg bvhfit_core assimp::assimp fmt::fmt)
add_library(bvhfit_draw MODULE ${CMAKE_CURRENT_SOURCE_DIR}/render/draw/draw.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render/draw/gif.cpp ${CMAKE_CURRENT_SOURCE_DIR}/render/draw/draw_module.cpp)
target_link_libraries(bvhfit_draw PRIVATE bvhfit_render bvhfit_core PkgConfig::CAIRO GIF::GIF fmt::fmt)
add_library(bvhfit_ceres MODULE ${PROJECT_SOURCE_DIR}/solver/ceres/fit_ceres.cpp
  ${PROJECT_SOURCE_DIR}/solver/ceres/ceres_module.cpp)
target_link_libraries(bvhfit_ceres PRIVATE bvhfit_core Ceres::ceres)
set_target_properties(bvhfit_assimp bvhfit_draw bvhfit_ceres PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${BVHFIT_MODULE_OUTPUT_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
foreach(module bvhfit_assimp bvhfit_draw bvhfit_ceres)
  target_link_options(${module} PRIVATE -Wl,--exclude-libs,ALL -Wl,--as-needed
    -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/module_exports.map)
  set_property(TARGET ${module} APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/module_exports.map)
  # Every symbol resolved when it is linked; not with sanitizers (tools/fuzz too), whose
  # runtime a shared object leaves to the executable.
  if(NOT BVHFIT_SANITIZE AND NOT BVHFIT_FUZZ)
    target_link_options(${module} PRIVATE -Wl,-z,defs)
  endif()
endforeach()
# Every target that runs bvhfit code depends on this, so the modules are always built.
add_custom_target(bvhfit_modules)
add_dependencies(bvhfit_modules bvhfit_assimp bvhfit_draw bvhfit_ceres)

# Everything the subcommands share (helpers for options, exit codes, JSON reports).
file(GLOB BVHFIT_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*.cpp)
add_library(bvhfit_app STATIC ${BVHFIT_APP_SOURCES})
target_link_libraries(bvhfit_app PUBLIC bvhfit_solver bvhfit_render PRIVATE fmt::fmt nlohmann_json::nlohmann_json
  TinyGLTF::TinyGLTF)
# The public API (include/bvhfit/bvhfit.h) is implemented here, over the app layer (app/api.cpp).
target_include_directories(bvhfit_app PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/app/api.cpp PROPERTIES
  COMPILE_DEFINITIONS BVHFIT_VERSION_STRING="${PROJECT_VERSION}")

file(GLOB BVHFIT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(bvhfit ${BVHFIT_CLI_SOURCES})
target_precompile_headers(bvhfit PRIVATE <CLI/CLI.hpp> <string> <vector>)
target_link_libraries(bvhfit PRIVATE bvhfit_app CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
add_dependencies(bvhfit bvhfit_modules)

file(GLOB BVHFIT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
find_package(assimp QUIET)
if(assimp_FOUND AND BVHFIT_BENCH_SOURCES)
  add_executable(bvhfit-bench ${BVHFIT_BENCH_SOURCES})
  target_link_libraries(bvhfit-bench PRIVATE bvhfit_app assimp::assimp Ceres::ceres fmt::fmt nlohmann_json::nlohmann_json)
  add_dependencies(bvhfit-bench bvhfit_modules)
  # `bench api` runs tools/python/bench_apply.py from the source tree.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_api.cpp PROPERTIES
    COMPILE_DEFINITIONS BVHFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

file(GLOB BVHFIT_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp)
if(BVHFIT_EVAL_SOURCES)
  add_executable(bvhfit-eval ${BVHFIT_EVAL_SOURCES})
  target_link_libraries(bvhfit-eval PRIVATE bvhfit_app fmt::fmt nlohmann_json::nlohmann_json)
  add_dependencies(bvhfit-eval bvhfit_modules)
endif()

file(GLOB BVHFIT_GEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen/*.cpp)
if(BVHFIT_GEN_SOURCES)
  add_executable(bvhfit-gen ${BVHFIT_GEN_SOURCES})
  target_link_libraries(bvhfit-gen PRIVATE bvhfit_app fmt::fmt)
  add_dependencies(bvhfit-gen bvhfit_modules)
endif()
