robot: {plugin: mock, noise_mm: 0.5}
vision: {plugin: projected}
learner: {plugin: spsa, spsa: {c_mm: 20, alpha: 1.5}}
cameras:
  width: 160
  height: 120
  grid: {rows: 13, cols: 20}
  a: {position_mm: [-150, 100, 80], look_at_mm: [300, 0, 0], fov_deg: 60}
  b: {position_mm: [-150, -100, 80], look_at_mm: [300, 0, 0], fov_deg: 60}
targets: {min_mm: [600, -200, 450], max_mm: [900, 200, 750]}
database: {path: /tmp/x.db}
