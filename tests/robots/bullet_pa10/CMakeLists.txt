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
