# CALFREE_BUILD_FUZZERS: builds the libFuzzer targets of fuzz/ (docs/fuzzing.md). Included by the
# top-level CMakeLists before any target exists, because every project target must carry the
# coverage instrumentation and the sanitizers: the fuzzers are only as good as what they see.
option(CALFREE_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang only; docs/fuzzing.md)"
       OFF)
if(CALFREE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR
      "CALFREE_BUILD_FUZZERS=ON needs clang (libFuzzer), but the compilers are "
      "${CMAKE_C_COMPILER_ID}/${CMAKE_CXX_COMPILER_ID}. Configure a fresh build folder with "
      "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++, or run scripts/fuzz.sh.")
  endif()
  if(CALFREE_SANITIZE)
    message(FATAL_ERROR "CALFREE_BUILD_FUZZERS=ON brings its own sanitizers; leave CALFREE_SANITIZE "
                        "empty")
  endif()
  # fuzzer-no-link: coverage feedback in every object; the fuzzer binaries add -fsanitize=fuzzer
  # (libFuzzer's main) at link time. Any UB aborts, so libFuzzer records it as a crash.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
