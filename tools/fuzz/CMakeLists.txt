# libFuzzer targets (clang only), built by tools/fuzz.sh in build-fuzz with -DBVHFIT_FUZZ=ON.
# The parser libraries get coverage instrumentation plus ASan/UBSan here, so a plain
# `cmake -DBVHFIT_FUZZ=ON` is enough; the fuzz executables link libFuzzer's main.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "BVHFIT_FUZZ needs clang (CXX=clang++): libFuzzer is a clang feature")
endif()

set(BVHFIT_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
foreach(lib bvhfit_core bvhfit_cfg bvhfit_heuristics)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${BVHFIT_FUZZ_SANITIZERS})
  # Anything linking an instrumented library needs the sanitizer runtimes.
  target_link_options(${lib} INTERFACE -fsanitize=address,undefined)
endforeach()

# name -> library it exercises
set(BVHFIT_FUZZ_TARGETS bvh:bvhfit_core cfg:bvhfit_cfg map:bvhfit_heuristics rig:bvhfit_core gltf_json:bvhfit_core)
foreach(entry ${BVHFIT_FUZZ_TARGETS})
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 lib)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${BVHFIT_FUZZ_SANITIZERS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE ${lib})
endforeach()
