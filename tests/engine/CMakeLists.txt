# Plugins that are wrong on purpose, each alone in a folder of its own so a test can point the
# loader at exactly one of them.
set(bad_root "${CMAKE_CURRENT_BINARY_DIR}/bad_plugins")
function(bad_plugin case name source)
  calfree_add_plugin(${name} SOURCES ${source} NO_INSTALL ${ARGN})
  set_target_properties(calfree_plugin_${name} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY "${bad_root}/${case}")
  set(bad_targets ${bad_targets} calfree_plugin_${name} PARENT_SCOPE)
endfunction()
bad_plugin(no_entry noentry bad_plugins/no_entry.cpp)
bad_plugin(abi_version badabi bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_badabi PRIVATE BAD_CASE=1 BAD_NAME="badabi")
bad_plugin(handshake badshake bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_badshake PRIVATE BAD_CASE=2 BAD_NAME="badshake")
bad_plugin(sdk_version badsdk bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_badsdk PRIVATE BAD_CASE=3 BAD_NAME="badsdk")
bad_plugin(older older bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_older PRIVATE BAD_CASE=4 BAD_NAME="older")
# built as if elsewhere, so its symbols are missing at load time, not at link time (-z undefs
# after calfree_add_plugin's -z defs): against libstdc++'s old std::string ABI, and with a
# symbol nothing defines
bad_plugin(other_stdlib oldabi bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_oldabi PRIVATE BAD_CASE=0 BAD_NAME="oldabi"
                           _GLIBCXX_USE_CXX11_ABI=0 CALFREE_ALLOW_ABI_MISMATCH)
target_link_options(calfree_plugin_oldabi PRIVATE "LINKER:-z,undefs")
bad_plugin(undefined undefsym bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_undefsym PRIVATE BAD_CASE=5 BAD_NAME="undefsym")
target_link_options(calfree_plugin_undefsym PRIVATE "LINKER:-z,undefs")
# a plugin on CALFREE_PLUGIN_PATH that claims a built-in plugin's name
bad_plugin(builtin_name fake_mock bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_fake_mock PRIVATE BAD_CASE=0 BAD_NAME="mock")
bad_plugin(throws thrower bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_thrower PRIVATE BAD_CASE=0 BAD_NAME="thrower")
# two different files that both claim the name "twin_name"
bad_plugin(duplicate dup_one bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_dup_one PRIVATE BAD_CASE=0 BAD_NAME="twin_name")
bad_plugin(duplicate dup_two bad_plugins/manifest.cpp)
target_compile_definitions(calfree_plugin_dup_two PRIVATE BAD_CASE=0 BAD_NAME="twin_name")
# plugins that work, then fail mid-episode where their config says (the engine's fault handling)
bad_plugin(faulty faulty_robot bad_plugins/faulty_robot.cpp)
bad_plugin(faulty faulty_vision bad_plugins/faulty_vision.cpp LINK calfree_projected_impl)
# a learner with a constraint across keys in its validate hook
bad_plugin(checked checked_learner bad_plugins/checked_learner.cpp)
# a file with a plugin's name that is not a shared library at all
file(MAKE_DIRECTORY "${bad_root}/not_shared")
file(WRITE "${bad_root}/not_shared/calfree-text.so" "this is not an ELF file\n")

add_executable(engine_test config_test.cpp loader_test.cpp cli_test.cpp plugin_fault_test.cpp
                           ball_filter_test.cpp bad_input_test.cpp truth_test.cpp
                           recovery_test.cpp conformance_test.cpp sections_test.cpp shares_test.cpp
                           tip_memory_test.cpp aim_test.cpp)
target_include_directories(engine_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(engine_test PRIVATE calfree::engine GTest::gtest_main GTest::gmock
                      nlohmann_json::nlohmann_json PkgConfig::CPPHTTPLIB)
target_compile_definitions(engine_test PRIVATE
  CALFREE_BIN="$<TARGET_FILE:calfree>"
  BAD_PLUGIN_ROOT="${bad_root}"
  PLUGIN_DIR="${CALFREE_PLUGIN_OUTPUT_DIR}"
  TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  CALFREE_CONFIGS="${PROJECT_SOURCE_DIR}/configs")
add_dependencies(engine_test calfree calfree_plugin_mock calfree_plugin_projected
                 calfree_plugin_neighbour_spsa calfree_plugin_spsa calfree_plugin_database_only
                 calfree_plugin_serial calfree_plugin_captured ${bad_targets})
calfree_warnings(engine_test)
gtest_discover_tests(engine_test DISCOVERY_TIMEOUT 60)

# Messages that name what is missing, and `check --session`'s account of the rig (issue 15):
# the real simulated PA-10 with the projected and rendered cameras
add_executable(engine_missing_test missing_test.cpp)
target_include_directories(engine_missing_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(engine_missing_test PRIVATE calfree::engine GTest::gtest_main GTest::gmock
                      nlohmann_json::nlohmann_json)
target_compile_definitions(engine_missing_test PRIVATE
  CALFREE_BIN="$<TARGET_FILE:calfree>"
  TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(engine_missing_test calfree calfree_plugin_bullet_pa10 calfree_plugin_projected
                 calfree_plugin_rendered calfree_plugin_neighbour_spsa)
calfree_warnings(engine_missing_test)
math(EXPR missing_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
gtest_discover_tests(engine_missing_test DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT ${missing_timeout})

# calfree_add_plugin links with -z defs: the same plugin with a symbol nothing defines, built by
# the test, must fail to link, naming the symbol (CALFREE_TEST_ZDEFS: where it must not, the test
# says so and is skipped)
bad_plugin(zdefs zdefs_probe bad_plugins/manifest.cpp)
list(REMOVE_ITEM bad_targets calfree_plugin_zdefs_probe)
target_compile_definitions(calfree_plugin_zdefs_probe PRIVATE BAD_CASE=5 BAD_NAME="zdefs")
set_target_properties(calfree_plugin_zdefs_probe PROPERTIES EXCLUDE_FROM_ALL ON)
if(CALFREE_TEST_ZDEFS STREQUAL "defs")
  add_test(NAME Loader.AddPluginLinksWithZDefs
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target calfree_plugin_zdefs_probe)
  set_tests_properties(Loader.AddPluginLinksWithZDefs PROPERTIES
    PASS_REGULAR_EXPRESSION "undefined reference to .calfree::test::defined_nowhere\\(int\\)")
else()
  add_test(NAME Loader.AddPluginLinksWithZDefs
           COMMAND ${CMAKE_COMMAND} -E echo "skipped: no -z defs with a sanitizer under Clang")
  set_tests_properties(Loader.AddPluginLinksWithZDefs PROPERTIES SKIP_REGULAR_EXPRESSION skipped)
endif()

# docs/bad-input.md: every row names a test that one of the test programs lists
add_executable(bad_input_doc_test bad_input_doc_test.cpp)
target_include_directories(bad_input_doc_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bad_input_doc_test PRIVATE GTest::gtest_main)
target_compile_definitions(bad_input_doc_test PRIVATE
  CALFREE_DOCS="${PROJECT_SOURCE_DIR}/docs"
  TEST_BIN_DIR="$<TARGET_FILE_DIR:engine_test>")
# the programs whose tests the table names (they must exist when it runs)
add_dependencies(bad_input_doc_test engine_test engine_missing_test jobs_test crash_safety_test hardware_test mpi_test
                 learning_cli_test learning_database_file_test bullet_pa10_chain_test
                 bullet_pa10_robot_test calfree_serial_protocol_test calfree_serial_driver_test
                 calfree_twin_test vision_captured_test)
calfree_warnings(bad_input_doc_test)
gtest_discover_tests(bad_input_doc_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# docs/config.md is generated from the schemas; this fails when the two drift apart
add_test(NAME Docs.ConfigReferenceMatchesCode
         COMMAND sh -c "$<TARGET_FILE:calfree> reference | diff -u ${PROJECT_SOURCE_DIR}/docs/config.md - && echo 'docs/config.md matches the code'")

# `calfree conformance` on every backend the tree builds (issue 19): each kind's contract checks
# on the plugin file as calfree_add_conformance_test() runs them for an author's plugin. Robots
# alone; visions on the simulated PA-10 (sim.yaml) and projected on the mock too; learners on
# the PA-10 with projected cameras (what pretraining runs). The serial driver's and the captured
# cameras' runs over `calfree twin` are in tests/robots/serial and tests/vision/captured
# (tests/support/conformance_twin.sh).
math(EXPR conformance_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
foreach(plugin mock bullet_pa10 projected rendered)
  calfree_add_conformance_test(${plugin} TIMEOUT ${conformance_timeout})
endforeach()
calfree_add_conformance_test(projected SET robot.plugin=mock
                             TEST_NAME calfree.conformance.projected.mock
                             TIMEOUT ${conformance_timeout})
foreach(plugin spsa neighbour_spsa database_only)
  calfree_add_conformance_test(${plugin} SET vision.plugin=projected
                               TIMEOUT ${conformance_timeout})
endforeach()
