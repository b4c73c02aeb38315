# The SDK: parameters, the in-memory database, and (against an installed calfree) its headers
# alone and the two out-of-tree examples.
add_executable(sdk_test params_test.cpp database_test.cpp robot_contract_test.cpp
                        vision_contract_test.cpp learner_contract_test.cpp)
target_link_libraries(sdk_test PRIVATE calfree::sdk GTest::gtest_main)
calfree_warnings(sdk_test)
gtest_discover_tests(sdk_test DISCOVERY_TIMEOUT 60)

add_test(NAME Sdk.ExamplePluginBuildsAgainstInstalledSdk
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/example_install_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${CALFREE_TEST_ZDEFS})
set_tests_properties(Sdk.ExamplePluginBuildsAgainstInstalledSdk PROPERTIES TIMEOUT 600)
