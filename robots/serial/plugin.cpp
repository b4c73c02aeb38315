// The `serial` robot plugin: the hardware arm behind the calfree serial protocol.
#include <calfree/plugin.hpp>
#include <calfree/serial/serial_robot.hpp>

CALFREE_REGISTER_ROBOT(calfree::serial::SerialRobot, "serial", "1.0.0",
                       "arm controller on a serial line (calfree serial protocol, "
                       "docs/serial-protocol.md)")
