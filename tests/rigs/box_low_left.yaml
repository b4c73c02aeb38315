# the target box lower and to one side, the ball's circle in it
include: ../../configs/sim.yaml
targets:
  min_mm: [550, -300, 380]
  max_mm: [800, 0, 620]
track:
  center_mm: [680, -150, 500]
