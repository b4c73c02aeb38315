# serial: the hardware robot backend and its wire protocol.
#   calfree_serial_protocol  framing, CRC, payloads, parser (also used by the twin's device)
#   calfree_serial_impl      termios port and the SerialRobot driver (tests link it directly)
#   calfree-serial.so        the plugin
add_library(calfree_serial_protocol STATIC protocol.cpp)
target_include_directories(calfree_serial_protocol PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calfree_serial_protocol PUBLIC calfree::sdk)
set_target_properties(calfree_serial_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)
calfree_warnings(calfree_serial_protocol)

add_library(calfree_serial_impl STATIC serial_port.cpp serial_robot.cpp)
target_link_libraries(calfree_serial_impl PUBLIC calfree_serial_protocol calfree::sdk
                      PRIVATE spdlog::spdlog)
set_target_properties(calfree_serial_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)
calfree_warnings(calfree_serial_impl)

calfree_add_plugin(serial SOURCES plugin.cpp LINK calfree_serial_impl)
