include: sim.yaml
cameras:
  a: &cam {position_mm: &p [-150, 100, 80], look_at_mm: [300, 0, 0], fov_deg: 60}
  b: *cam
targets: {min_mm: *p, max_mm: [900, 200, 750]}
eval: {targets: 0x10, seed: 1e3}
