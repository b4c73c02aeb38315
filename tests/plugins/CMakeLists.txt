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

# The two examples built in the tree as well (their out-of-tree build against the installed SDK
# is the test above), each into a folder of its own, off the program's plugin folder, and held
# to the robot contract as their own CMakeLists hold them (calfree_add_conformance_test).
foreach(example example:example_point:point_robot example_scene:example_scene:scene_robot
                example_learner:example_greedy:greedy_learner)
  string(REPLACE ":" ";" parts ${example})
  list(GET parts 0 dir)
  list(GET parts 1 plugin)
  list(GET parts 2 source)
  calfree_add_plugin(${plugin} SOURCES ${PROJECT_SOURCE_DIR}/plugins/${dir}/${source}.cpp
                     NO_INSTALL)
  set_target_properties(calfree_plugin_${plugin} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/examples/${dir}")
  calfree_add_conformance_test(${plugin} CONFIG ${PROJECT_SOURCE_DIR}/plugins/${dir}/${dir}.yaml)
endforeach()

# A plugin compiled with the other libstdc++ string ABI than the SDK's cannot link against it
# (its std::string is another type): plugin.hpp refuses it at compile time, one line naming the
# fix, where the link would have listed mangled undefined symbols. The test passes when the
# compiler prints that line (it fails to compile on purpose).
if(CALFREE_SDK_CXX11_ABI GREATER_EQUAL 0)
  math(EXPR other_abi "1 - ${CALFREE_SDK_CXX11_ABI}")
  get_target_property(eigen_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  set(include_flags -I${PROJECT_SOURCE_DIR}/plugins/include -I${PROJECT_BINARY_DIR}/plugins/include)
  foreach(dir ${eigen_dirs})
    list(APPEND include_flags -I${dir})
  endforeach()
  add_test(NAME Sdk.AnotherStringAbiIsRefusedAtCompileTime
           COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -D_GLIBCXX_USE_CXX11_ABI=${other_abi}
                   ${include_flags} -x c++ ${CMAKE_CURRENT_SOURCE_DIR}/../engine/bad_plugins/manifest.cpp)
  set_tests_properties(Sdk.AnotherStringAbiIsRefusedAtCompileTime PROPERTIES
    PASS_REGULAR_EXPRESSION
    "compiled with another libstdc\\+\\+ string ABI \\(_GLIBCXX_USE_CXX11_ABI\\) than the calfree SDK was built with: remove -D_GLIBCXX_USE_CXX11_ABI")
endif()
