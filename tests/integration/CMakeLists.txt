# End-to-end tests through the calfree program. hardware_test: the hardware path of issue 7 (the
# real `calfree twin` in the background, configs/hardware.yaml unchanged but for --set of the
# port and the stream URLs), its faults included. The twin needs the plugins of the simulation.
add_executable(hardware_test hardware_test.cpp)
target_include_directories(hardware_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(hardware_test PRIVATE GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
target_compile_definitions(hardware_test PRIVATE
  CALFREE_BIN="$<TARGET_FILE:calfree>"
  TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  CALFREE_CONFIGS="${PROJECT_SOURCE_DIR}/configs"
  CALFREE_TEST_TIME_SCALE=${CALFREE_TEST_TIME_SCALE})
add_dependencies(hardware_test calfree calfree_plugin_bullet_pa10 calfree_plugin_rendered
                 calfree_plugin_projected calfree_plugin_captured calfree_plugin_serial
                 calfree_plugin_neighbour_spsa calfree_plugin_spsa calfree_plugin_database_only)
calfree_warnings(hardware_test)
math(EXPR hardware_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
gtest_discover_tests(hardware_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${hardware_timeout}
                     LABELS integration)
