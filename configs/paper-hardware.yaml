# The paper's experiment on the arm: configs/paper.yaml with the robot and vision sections of
# configs/hardware.yaml (the real arm over its serial line, the real cameras). Everything else,
# rig, units, learner and database, is the paper rig's, so a paper database runs here unchanged.
# With `calfree twin --config configs/paper.yaml` standing in for the arm (scripts/paper.sh):
#   calfree twin --config configs/paper.yaml --serial-link /tmp/calfree-arm \
#     --http 127.0.0.1:8090 --target-on-home
#   calfree pretrain --config configs/paper-hardware.yaml --set robot.port=/tmp/calfree-arm
include: paper.yaml
robot:
  plugin: serial
  port: /dev/ttyUSB0
  baud: 115200
  timeout_s: 0.5
  move_timeout_s: 30
  retries: 3
vision:
  plugin: captured
  sources:
    - http://127.0.0.1:8090/camera/0.mjpg
    - http://127.0.0.1:8090/camera/1.mjpg
  drain_max_frames: 1000
pretrain:
  vision: ""            # no simulation shortcut on the arm
