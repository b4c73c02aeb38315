# 40 degree lenses (the default 60)
include: ../../configs/sim.yaml
cameras:
  a: {fov_deg: 40}
  b: {fov_deg: 40}
