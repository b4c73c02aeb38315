# tests/fuzz: replays every seed of fuzz/corpus/<target>/ and every crash input kept in
# fuzz/regressions/<target>/ through the fuzz target's own LLVMFuzzerTestOneInput, in the normal
# build (no clang, no libFuzzer), so a crash the fuzzers found stays fixed. One executable per
# target: each source defines the same entry point.
function(calfree_fuzz_replay target)
  cmake_parse_arguments(ARG "" "" "LINK;PLUGINS" ${ARGN})
  set(exe fuzz_${target}_replay)
  add_executable(${exe} replay_test.cpp ${PROJECT_SOURCE_DIR}/fuzz/${target}.cpp)
  target_link_libraries(${exe} PRIVATE ${ARG_LINK} GTest::gtest_main)
  target_compile_definitions(${exe} PRIVATE
    CALFREE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
    FUZZ_TARGET="${target}"
    FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/fuzz/corpus/${target}"
    FUZZ_REGRESSIONS="${PROJECT_SOURCE_DIR}/fuzz/regressions/${target}")
  calfree_warnings(${exe})
  foreach(plugin IN LISTS ARG_PLUGINS)
    add_dependencies(${exe} calfree_plugin_${plugin})
  endforeach()
  gtest_discover_tests(${exe} TEST_PREFIX "${target}." DISCOVERY_TIMEOUT 60)
endfunction()

# the config fuzzer loads the real plugins from the program folder (bin/../lib/calfree/plugins)
calfree_fuzz_replay(config_fuzzer LINK calfree::engine
  PLUGINS mock bullet_pa10 serial rendered projected captured spsa neighbour_spsa database_only)
calfree_fuzz_replay(serial_frame_fuzzer LINK calfree_serial_protocol)
calfree_fuzz_replay(database_file_fuzzer LINK calfree::database_file)
