# The hardware config: configs/sim.yaml with the real arm and the real cameras. Only the robot
# and vision sections differ; the cameras (rig and grid), learner and database are the
# simulation's, so a database pretrained in simulation runs here unchanged.
#
# With no arm at hand, `calfree twin` stands in for it (docs/serial-protocol.md):
#   calfree twin --config configs/sim.yaml --serial-link /tmp/calfree-arm --http 127.0.0.1:8090
#   calfree move --config configs/hardware.yaml --set robot.port=/tmp/calfree-arm --by 10,0,0
include: sim.yaml
robot:
  plugin: serial
  port: /dev/ttyUSB0   # the arm controller's serial device (or the twin's --serial-link)
  baud: 115200
  timeout_s: 0.5       # reply timeout per frame
  move_timeout_s: 30   # longest move until the device reports it done
  retries: 3           # lost or corrupted replies tolerated per command
vision:
  plugin: captured
  # camera A and camera B: MJPEG streams (the twin's defaults), device indices or recordings
  sources:
    - http://127.0.0.1:8090/camera/0.mjpg
    - http://127.0.0.1:8090/camera/1.mjpg
