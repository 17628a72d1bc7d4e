# Thin mains over the libraries. CLI11 lives only in the CLI's translation units,
# which share one precompiled header.
file(GLOB BVHFIT_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/render/*.cpp)
add_library(bvhfit_render STATIC ${BVHFIT_RENDER_SOURCES})
target_link_libraries(bvhfit_render PUBLIC bvhfit_core bvhfit_cfg PRIVATE PkgConfig::CAIRO GIF::GIF fmt::fmt
  TinyGLTF::TinyGLTF)

find_package(assimp REQUIRED)  # tools/app/output_assimp.cpp: .dae/.fbx output onto Assimp rigs
# Everything the subcommands share (helpers for options, exit codes, JSON reports).
file(GLOB BVHFIT_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*.cpp)
add_library(bvhfit_app STATIC ${BVHFIT_APP_SOURCES})
target_link_libraries(bvhfit_app PUBLIC bvhfit_solver bvhfit_render PRIVATE fmt::fmt nlohmann_json::nlohmann_json
  TinyGLTF::TinyGLTF assimp::assimp)
# The public API (include/bvhfit/bvhfit.h) is implemented here, over the app layer (app/api.cpp).
target_include_directories(bvhfit_app PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/app/api.cpp PROPERTIES
  COMPILE_DEFINITIONS BVHFIT_VERSION_STRING="${PROJECT_VERSION}")

file(GLOB BVHFIT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(bvhfit ${BVHFIT_CLI_SOURCES})
target_precompile_headers(bvhfit PRIVATE <CLI/CLI.hpp> <string> <vector>)
target_link_libraries(bvhfit PRIVATE bvhfit_app CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)

file(GLOB BVHFIT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
find_package(assimp QUIET)
if(assimp_FOUND AND BVHFIT_BENCH_SOURCES)
  add_executable(bvhfit-bench ${BVHFIT_BENCH_SOURCES})
  target_link_libraries(bvhfit-bench PRIVATE bvhfit_app assimp::assimp fmt::fmt nlohmann_json::nlohmann_json)
  # `bench api` runs tools/python/bench_apply.py from the source tree.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_api.cpp PROPERTIES
    COMPILE_DEFINITIONS BVHFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

file(GLOB BVHFIT_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp)
if(BVHFIT_EVAL_SOURCES)
  add_executable(bvhfit-eval ${BVHFIT_EVAL_SOURCES})
  target_link_libraries(bvhfit-eval PRIVATE bvhfit_app fmt::fmt nlohmann_json::nlohmann_json)
endif()

file(GLOB BVHFIT_GEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen/*.cpp)
if(BVHFIT_GEN_SOURCES)
  add_executable(bvhfit-gen ${BVHFIT_GEN_SOURCES})
  target_link_libraries(bvhfit-gen PRIVATE bvhfit_app fmt::fmt)
endif()
