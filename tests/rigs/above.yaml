# camera A above the tool looking down and forward, camera B beside it
include: ../../configs/sim.yaml
cameras:
  a: {position_mm: [-100, 0, 220], look_at_mm: [250, 0, -130]}
  b: {position_mm: [-150, -120, 60], look_at_mm: [300, 0, 0]}
