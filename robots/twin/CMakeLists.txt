# twin: a stand-in for the hardware (not a plugin). `calfree twin` builds on it:
#   SerialDevice   the device side of the serial protocol, for any calfree::Robot
#   PtyLink        a pseudo-terminal pair with a symlink to its slave device
#   MjpegServer    camera images as MJPEG over HTTP (cpp-httplib, Debian's compiled build)
#   HardwareTwin   the three together for a simulated robot: what `calfree twin` runs
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
add_library(calfree_twin STATIC serial_device.cpp pty.cpp mjpeg_server.cpp hardware_twin.cpp)
target_include_directories(calfree_twin PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calfree_twin
  PUBLIC calfree_serial_protocol calfree::sdk opencv_core
  PRIVATE PkgConfig::CPPHTTPLIB spdlog::spdlog opencv_imgcodecs Threads::Threads)
set_target_properties(calfree_twin PROPERTIES POSITION_INDEPENDENT_CODE ON)
calfree_warnings(calfree_twin)
