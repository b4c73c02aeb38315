# tests/vision: the vision library (grid, geometry, detector, renderer, recorder, live view) here,
# and each backend in its own folder (rendered/, projected/, captured/).
add_library(calfree_vision_test_support STATIC support/support.cpp)
target_include_directories(calfree_vision_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(calfree_vision_test_support PUBLIC calfree_vision PRIVATE opencv_imgcodecs)
calfree_warnings(calfree_vision_test_support)

# calfree_vision_test(NAME [LINK targets...]): tests/vision/.../NAME.cpp -> vision_NAME
function(calfree_vision_test name)
  cmake_parse_arguments(ARG "" "" "LINK" ${ARGN})
  add_executable(vision_${name} ${name}.cpp)
  target_link_libraries(vision_${name} PRIVATE calfree_vision_test_support ${ARG_LINK}
                        GTest::gtest_main)
  calfree_warnings(vision_${name})
  gtest_discover_tests(vision_${name} DISCOVERY_TIMEOUT 60)
endfunction()

calfree_vision_test(grid_test)
calfree_vision_test(geometry_test)
calfree_vision_test(detector_test LINK opencv_imgcodecs)
calfree_vision_test(renderer_test LINK Threads::Threads)
calfree_vision_test(recorder_test LINK opencv_imgcodecs opencv_videoio)
calfree_vision_test(live_view_test)

calfree_vision_test(plugins_test LINK opencv_imgcodecs ${CMAKE_DL_LIBS})
target_compile_definitions(vision_plugins_test PRIVATE
  CALFREE_TEST_PLUGIN_DIR="${CALFREE_PLUGIN_OUTPUT_DIR}")
add_dependencies(vision_plugins_test calfree_plugin_rendered calfree_plugin_projected
                 calfree_plugin_captured calfree_plugin_mock)

calfree_add_subdirs()
