# tests/engine_plot: the PLplot figure module (engine/src/plot.cpp).
add_executable(plot_test plot_test.cpp)
target_link_libraries(plot_test PRIVATE calfree::plot ${OpenCV_LIBS} Threads::Threads
                      GTest::gtest_main)
target_compile_definitions(plot_test PRIVATE TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
calfree_warnings(plot_test)
gtest_discover_tests(plot_test DISCOVERY_TIMEOUT 60)
