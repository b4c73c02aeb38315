# 80 degree lenses, a coarse grid (9 x 14 cells)
include: ../../configs/sim.yaml
cameras:
  grid: {rows: 9, cols: 14}
  a: {fov_deg: 80}
  b: {fov_deg: 80}
