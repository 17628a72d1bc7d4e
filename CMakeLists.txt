cmake_minimum_required(VERSION 3.18)
project(bvhfit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(BVHFIT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(BVHFIT_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(BVHFIT_TESTS "Build the tests" ON)
if(BVHFIT_SANITIZE)
  # Eigen switches to its own aligned allocator under ASan (Memory.h), while libceres,
  # built without it, uses malloc: Eigen objects made in Ceres and freed here (gradient
  # checker results) would be freed with the wrong function. glibc and ASan malloc are
  # 16-byte aligned, which is all Eigen needs here (no AVX flags).
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(FastFloat REQUIRED)
# xxHash (libxxhash-dev) for batch's content hashes, header only (XXH_INLINE_ALL): nothing to link.
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(GIF REQUIRED)
# libdraco (which Assimp links) exports its own, different copy of tinygltf's functions.
# libtinygltf must come before it in every binary's library search order, or tinygltf
# calls bind to draco's copy, whose structs do not match (TinyGLTF's destructor then
# frees stack memory). Linking it to every target puts it first.
link_libraries(TinyGLTF::TinyGLTF)

include(GNUInstallDirs)
# Layers, one way: src <- cfg, src <- heuristics <- solver; tools are thin mains.
add_subdirectory(src)
add_subdirectory(cfg)
add_subdirectory(heuristics)
add_subdirectory(solver)
add_subdirectory(tools)
if(BVHFIT_FUZZ)
  add_subdirectory(tools/fuzz)
endif()
# `cmake --install build --prefix P`: the static libraries, include/bvhfit, the CLI, the
# CMake package bvhfit::bvhfit and bvhfit.pc (tools/install/).
add_subdirectory(tools/install)
# The Python module (tools/python/), when Python 3 and pybind11 are found.
add_subdirectory(tools/python)

if(BVHFIT_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
