# both cameras half as far from the tip
include: ../../configs/sim.yaml
cameras:
  a: {position_mm: [-75, 50, 40]}
  b: {position_mm: [-75, -50, 40]}
