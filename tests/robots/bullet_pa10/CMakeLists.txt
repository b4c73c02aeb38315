# Tests of the bullet_pa10 robot backend: the URDF chain, IK, and the robot (real Bullet worlds).
foreach(t chain_test robot_test)
  add_executable(bullet_pa10_${t} ${t}.cpp)
  target_link_libraries(bullet_pa10_${t} PRIVATE calfree_bullet_pa10_impl GTest::gtest_main
                        Threads::Threads ${CMAKE_DL_LIBS})
  target_compile_definitions(bullet_pa10_${t} PRIVATE
    CALFREE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    CALFREE_MODELS_SOURCE_DIR="${PROJECT_SOURCE_DIR}/robots/models"
    CALFREE_BULLET_PA10_PLUGIN="$<TARGET_FILE:calfree_plugin_bullet_pa10>")
  calfree_warnings(bullet_pa10_${t})
  add_dependencies(bullet_pa10_${t} calfree_plugin_bullet_pa10)
  gtest_discover_tests(bullet_pa10_${t} DISCOVERY_TIMEOUT 60)
endforeach()

# Any serial arm, as the engine loads it (issue 15): the UR-like rig tests/rigs/ur_arm.yaml with
# the real plugins, in process (engine Setup) and through the calfree program.
add_executable(bullet_pa10_any_arm_test any_arm_test.cpp)
target_include_directories(bullet_pa10_any_arm_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bullet_pa10_any_arm_test PRIVATE calfree::engine GTest::gtest_main
                      GTest::gmock nlohmann_json::nlohmann_json)
target_compile_definitions(bullet_pa10_any_arm_test PRIVATE
  CALFREE_TESTS="${PROJECT_SOURCE_DIR}/tests"
  CALFREE_BIN="$<TARGET_FILE:calfree>"
  TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
calfree_warnings(bullet_pa10_any_arm_test)
add_dependencies(bullet_pa10_any_arm_test calfree calfree_plugin_bullet_pa10
                 calfree_plugin_projected calfree_plugin_rendered calfree_plugin_neighbour_spsa)
math(EXPR any_arm_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
gtest_discover_tests(bullet_pa10_any_arm_test DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT ${any_arm_timeout})
