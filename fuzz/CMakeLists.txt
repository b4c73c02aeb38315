# fuzz/: libFuzzer targets (docs/fuzzing.md), built when CALFREE_BUILD_FUZZERS=ON with clang.
# Each <target>.cpp defines LLVMFuzzerTestOneInput over the real project code; the same source is
# compiled once more into a GoogleTest replay of fuzz/corpus/<target>/ and fuzz/regressions/
# <target>/ in the normal (gcc) test suite (tests/fuzz/).
#
# The real plugins the config fuzzer loads, as `calfree check` does: the program folder's
# lib/calfree/plugins next to bin/.
set(CALFREE_FUZZ_PLUGINS mock bullet_pa10 serial rendered projected captured spsa neighbour_spsa
    database_only)

function(calfree_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LINK;PLUGINS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_LINK})
  target_compile_definitions(${name} PRIVATE CALFREE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  calfree_warnings(${name})
  foreach(plugin IN LISTS ARG_PLUGINS)
    add_dependencies(${name} calfree_plugin_${plugin})
  endforeach()
endfunction()

calfree_fuzzer(config_fuzzer LINK calfree::engine PLUGINS ${CALFREE_FUZZ_PLUGINS})
calfree_fuzzer(serial_frame_fuzzer LINK calfree_serial_protocol)
calfree_fuzzer(database_file_fuzzer LINK calfree::database_file)

# writes the generated seeds (frames made by encode(), database files made by DatabaseFile)
add_executable(fuzz_make_corpus make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE calfree_serial_protocol calfree::database_file
                      SQLite::SQLite3)
calfree_warnings(fuzz_make_corpus)

add_custom_target(fuzzers DEPENDS config_fuzzer serial_frame_fuzzer database_file_fuzzer)
