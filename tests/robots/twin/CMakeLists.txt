add_executable(calfree_twin_test device_test.cpp pty_test.cpp mjpeg_test.cpp
               ${PROJECT_SOURCE_DIR}/robots/mock/mock_robot.cpp)
target_include_directories(calfree_twin_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_twin_test PRIVATE calfree_twin calfree_serial_impl
                      PkgConfig::CPPHTTPLIB ${OpenCV_LIBS} GTest::gtest_main)
calfree_warnings(calfree_twin_test)
gtest_discover_tests(calfree_twin_test DISCOVERY_TIMEOUT 60)
