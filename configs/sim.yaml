# calfree's embedded default: the simulated PA-10 (Bullet) with two hand-eye cameras rendered
# offscreen (OSMesa) and the paper's three movement patterns (neighbour_spsa). `calfree check`
# prints every key with its default; docs/config.md documents each one.
robot:
  plugin: bullet_pa10
  model: pa10_7c
  # kinematic: joints set to the IK solution (fast pretraining); full: Bullet dynamics with
  # joint motors (--set robot.dynamics=full); both reach the same poses within tolerance
  dynamics: kinematic
vision:
  plugin: rendered
learner:
  plugin: neighbour_spsa
  learn_visited: true   # every visited position also yields a sample (beyond the paper)
  search_window: 2      # the paper's search area (Fig. 8): +-2 cells in every index
  # the end condition follows the ball: J < stop_ball (r_A + r_B), r the ball's image radius in
  # each camera (the learners' default stop_ball 1; stop_J 50 px only where a vision backend
  # reports no radius). After a database move, up to db_corrections (3) more database moves from
  # where the tip is before SPSA takes over (closed-loop reaching)
cameras:
  # both cameras ride on the tool, behind and beside the white tip marker (the mount frame's
  # origin), looking forward past it; the tip is always in view (the hand-eye condition)
  width: 320
  height: 240
  grid: {rows: 13, cols: 20}
  a: {position_mm: [-150, 100, 80], look_at_mm: [300, 0, 0], fov_deg: 60}
  b: {position_mm: [-150, -100, 80], look_at_mm: [300, 0, 0], fov_deg: 60}
targets:
  # 300 x 400 x 300 mm (depth x across x high), in view of both cameras from home but for its
  # two near bottom corners (`calfree check --session`: 98 % of it)
  min_mm: [600, -200, 450]
  max_mm: [900, 200, 750]
database:
  path: out/calfree.db
pretrain:
  # pretraining episodes see the scene through `projected`, the exact projection through the
  # same cameras (rendered and projected agree within 1 px; tests/vision checks it); eval and
  # track then run on the rendered cameras. --set pretrain.vision=rendered renders them too.
  vision: projected
  episodes: 20000
  batch: 100
  seed: 1
eval:
  targets: 200
  seed: 7
track:
  duration_s: 20
  rate_hz: 100
  trajectory: circle
  speed_mm_s: 100
  center_mm: [750, 0, 600]
  radius_mm: 60
report:
  dir: out
