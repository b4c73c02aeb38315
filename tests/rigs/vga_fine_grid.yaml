# 640 x 480 images and a finer grid (20 x 30 cells)
include: ../../configs/sim.yaml
cameras:
  width: 640
  height: 480
  grid: {rows: 20, cols: 30}
