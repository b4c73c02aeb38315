# both cameras farther back and wider apart
include: ../../configs/sim.yaml
cameras:
  a: {position_mm: [-250, 160, 130]}
  b: {position_mm: [-250, -160, 130]}
