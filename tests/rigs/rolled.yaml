# the default pair, both images rolled 30 degrees about their optical axes (opposite ways)
include: ../../configs/sim.yaml
cameras:
  a: {up: [0, 0.5, 0.866]}
  b: {up: [0, -0.5, 0.866]}
