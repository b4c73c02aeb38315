include: sim.yaml
robot:
  dynamics: fulll
cameras:
  grid: 5
  width: -1
eval: {targets: [1, 2]}
