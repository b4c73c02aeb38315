add_executable(calfree_serial_protocol_test protocol_test.cpp)
target_link_libraries(calfree_serial_protocol_test PRIVATE calfree_serial_protocol GTest::gtest_main)
target_compile_definitions(calfree_serial_protocol_test PRIVATE
                           CALFREE_DOCS="${PROJECT_SOURCE_DIR}/docs")
calfree_warnings(calfree_serial_protocol_test)
gtest_discover_tests(calfree_serial_protocol_test DISCOVERY_TIMEOUT 60)

# the driver against the twin's device over a real pseudo-terminal, backed by the mock robot
add_executable(calfree_serial_driver_test driver_test.cpp
               ${PROJECT_SOURCE_DIR}/robots/mock/mock_robot.cpp)
target_include_directories(calfree_serial_driver_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../twin)
target_link_libraries(calfree_serial_driver_test PRIVATE calfree_serial_impl calfree_twin
                      GTest::gtest_main)
calfree_warnings(calfree_serial_driver_test)
gtest_discover_tests(calfree_serial_driver_test DISCOVERY_TIMEOUT 60)

# the driver against a device written from docs/serial-protocol.md alone
add_executable(calfree_serial_conformance_test conformance_test.cpp minimal_device.cpp)
target_link_libraries(calfree_serial_conformance_test PRIVATE calfree_serial_impl calfree_twin
                      GTest::gtest_main)
calfree_warnings(calfree_serial_conformance_test)
gtest_discover_tests(calfree_serial_conformance_test DISCOVERY_TIMEOUT 60)

# the serial driver held to the robot contract (calfree conformance) over `calfree twin`
add_test(NAME calfree.conformance.serial
         COMMAND ${PROJECT_SOURCE_DIR}/tests/support/conformance_twin.sh $<TARGET_FILE:calfree>
                 ${PROJECT_SOURCE_DIR}/configs serial)
math(EXPR serial_conformance_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
set_tests_properties(calfree.conformance.serial PROPERTIES TIMEOUT ${serial_conformance_timeout})
