# the 6-joint PA-10 (pa10_6c) instead of the 7-joint one
include: ../../configs/sim.yaml
robot:
  model: pa10_6c
