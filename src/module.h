// Optional parts of bvhfit that live in their own shared objects, loaded on first use, so a
// command that never reads an Assimp rig or draws a picture never maps Assimp or Cairo
// (with their X11/fontconfig/draco/... dependencies): start-up of every command pays only
// for the libraries it uses (issue 16).
//
//   libbvhfit_assimp.so  Assimp rigs (src/rig_assimp.h) and .dae/.fbx output
//                        (tools/app/output_assimp.h)
//   libbvhfit_draw.so    PNG/GIF pictures with Cairo and giflib (tools/render/render.h)
//   libbvhfit_ceres.so   the Ceres fit (solver/fit_ceres.h) with Ceres' 17 libraries
//                        (glog, SuiteSparse, LAPACK/BLAS, gfortran, OpenMP, ...)
//
// A module is a MODULE library built with the executables. It exports one extern "C"
// factory per interface, returning a pointer to a static table of function pointers whose
// first fields are a ModuleAbi; the code that calls it is the plain wrapper the header of
// that interface declares, so callers see ordinary functions.
//
// Where a module is looked for, first hit wins:
//   1. $BVHFIT_MODULE_DIR, when set and not empty (only there: tests point it at an empty
//      folder to see the error);
//   2. the folder of the running executable (/proc/self/exe) and its ../lib (the build
//      tree: build/bin and build/lib; an install: P/bin and P/lib, or P/<libdir>);
//   3. the folder of the shared object this code is linked into (the Python module,
//      build/python) and its ../lib;
//   4. the libdir of the configured install prefix;
//   5. the folders the dynamic loader searches for the program's own libraries, asked of it
//      (dlinfo): the program's RUNPATH (a program linked against the installed static
//      libraries through find_package(bvhfit) or bvhfit.pc gets one to the installed
//      libdir), LD_LIBRARY_PATH, the system folders; each tried by full path, because a
//      dlopen() by file name uses the RUNPATH of its caller only, and a sanitizer's
//      interceptor is then the caller;
//   6. the file name alone, the dynamic loader's own search.
// A module is loaded once per process and never unloaded (objects it made, such as a
// Rig's mesh, keep pointing into it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/status.h"

namespace bvhfit {

// First fields of every interface table. `abi` changes whenever any table or a type that
// crosses the boundary changes layout; the sizes catch a module left from another build.
struct ModuleAbi {
  std::uint32_t abi = 0;
  std::uint32_t table_size = 0;  // sizeof the interface table
};
constexpr std::uint32_t kModuleAbi = 1;

// The folders searched for `file_name`, in order (see above; no file is touched).
std::vector<std::string> ModuleSearchDirs();

// Loads `file_name` (e.g. "libbvhfit_assimp.so") once and calls its extern "C" factory
// `factory_symbol`, which returns the interface table; checks its ModuleAbi against
// `expected_table_size`. `purpose` says what needed it ("reading the Assimp rig x.fbx").
// Errors name every path tried with dlerror()'s reason. Thread-safe.
Status LoadModuleTable(const char* file_name, const char* factory_symbol, std::size_t expected_table_size,
                       const std::string& purpose, const void** table);

// Every shared object mapped into this process now (dl_iterate_phdr), with the paths the
// dynamic loader used. The CLI prints them at exit when BVHFIT_DEBUG_LOADED_LIBRARIES is
// set, so tests can see that a command did not load Assimp or Cairo.
std::vector<std::string> LoadedObjectPaths();

}  // namespace bvhfit
