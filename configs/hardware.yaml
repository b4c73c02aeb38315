# The hardware config: configs/sim.yaml with the real arm and the real cameras. Only the robot
# and vision sections differ (and pretrain.vision, a simulation shortcut); the cameras (rig and
# grid), learner and database are the simulation's, so a database pretrained in simulation runs
# here unchanged (its fingerprint is the cameras').
#
# With no arm at hand, `calfree twin` stands in for it (docs/serial-protocol.md):
#   calfree twin --config configs/sim.yaml --serial-link /tmp/calfree-arm --http 127.0.0.1:8090
#   calfree reach --config configs/hardware.yaml --set robot.port=/tmp/calfree-arm
#   calfree track --config configs/hardware.yaml --set robot.port=/tmp/calfree-arm
# and the paper's online establishment of the database on the arm (Fig. 7), one new target per
# episode (start the twin with --target-on-home; on the real arm a person moves the ball):
#   calfree pretrain --config configs/hardware.yaml --set robot.port=/tmp/calfree-arm -t 1
# A twin on another port: --set 'vision.sources=[http://127.0.0.1:PORT/camera/0.mjpg,
# http://127.0.0.1:PORT/camera/1.mjpg]'.
#
# Tracking takes sim.yaml's track section: track.aim 0.6 brings the tip's centre inside the
# ball, and track.remember_tip keeps it there while the ball hides the marker. A real ball the
# tool must not touch wants --set track.aim=0 (the database's goal, the marker about touching
# the ball); cameras not fixed on the tool's link want --set track.remember_tip=false.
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
  # each stream is read on a thread of its own (reader: thread), and an observation takes the
  # newest frame that came after it was asked for. With reader: inline, network cameras buffer
  # every frame sent while nobody looked (a long move: seconds of them): drain all of them, or
  # the observation after the move shows the arm before it
  drain_max_frames: 1000
pretrain:
  # sim.yaml pretrains through `projected`, which needs a simulated scene; on the arm every
  # episode sees through the cameras above. One arm: one worker (-t 1).
  vision: ""
  threads: 1
