# tests/learning: the database's SQLite store, SPSA, and the three learner strategies.
add_library(calfree_learning_test_support STATIC support/support.cpp)
target_include_directories(calfree_learning_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(calfree_learning_test_support PUBLIC calfree::sdk ${CMAKE_DL_LIBS})
target_compile_definitions(calfree_learning_test_support
  PRIVATE CALFREE_TEST_PLUGIN_DIR="${CALFREE_PLUGIN_OUTPUT_DIR}")
calfree_warnings(calfree_learning_test_support)

function(calfree_learning_test name)
  cmake_parse_arguments(ARG "" "" "LINK;PLUGINS" ${ARGN})
  add_executable(learning_${name} ${name}.cpp)
  target_include_directories(learning_${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(learning_${name} PRIVATE ${ARG_LINK} GTest::gtest_main)
  calfree_warnings(learning_${name})
  foreach(plugin IN LISTS ARG_PLUGINS)
    add_dependencies(learning_${name} calfree_plugin_${plugin})
  endforeach()
  gtest_discover_tests(learning_${name} DISCOVERY_TIMEOUT 60)
endfunction()

calfree_learning_test(database_file_test LINK calfree::database_file SQLite::SQLite3)
calfree_learning_test(spsa_test LINK calfree::learning calfree_learning_test_support)
calfree_learning_test(strategy_test
  LINK calfree::learning calfree_spsa_impl calfree_neighbour_spsa_impl calfree_database_only_impl
       calfree_learning_test_support
  PLUGINS mock projected spsa neighbour_spsa database_only)
calfree_learning_test(peers_test
  LINK calfree::learning calfree_learning_test_support
  PLUGINS mock projected broyden calibrated)
calfree_learning_test(pa10_integration_test
  LINK calfree_learning_test_support
  PLUGINS bullet_pa10 rendered spsa neighbour_spsa database_only)

# calfree reach and calfree db through the program itself
add_executable(learning_cli_test cli_test.cpp)
target_include_directories(learning_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(learning_cli_test PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(learning_cli_test PRIVATE CALFREE_BIN="$<TARGET_FILE:calfree>")
add_dependencies(learning_cli_test calfree calfree_plugin_mock calfree_plugin_projected
                 calfree_plugin_spsa calfree_plugin_neighbour_spsa calfree_plugin_database_only)
calfree_warnings(learning_cli_test)
gtest_discover_tests(learning_cli_test DISCOVERY_TIMEOUT 60)
