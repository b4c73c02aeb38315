# Pretrains on the example_scene plugin (a gantry tip with a simulated scene) through the
# simulated cameras:
#   CALFREE_PLUGIN_PATH=<its build folder> calfree pretrain -c example_scene.yaml
# Every section is written out, so the file stands alone wherever the folder is copied.
robot:
  plugin: example_scene
  home_mm: [450, 0, 600]
vision:
  # `projected`: the exact projection of the scene's markers (fast); `rendered` draws the scene
  # (OSMesa) and finds the markers by colour: --set vision.plugin=rendered
  plugin: projected
learner:
  plugin: neighbour_spsa
  learn_visited: true
cameras:
  # relative to the scene's mount frame: its origin at the tip, the base frame's axes. Both
  # cameras behind and beside the tip, looking forward past it: the tip always in view
  width: 320
  height: 240
  grid: {rows: 13, cols: 20}
  a: {position_mm: [-150, 100, 80], look_at_mm: [300, 0, 0], fov_deg: 60}
  b: {position_mm: [-150, -100, 80], look_at_mm: [300, 0, 0], fov_deg: 60}
targets:
  # in front of home, in view of both cameras from there (`calfree check --session -c FILE`)
  min_mm: [600, -200, 450]
  max_mm: [900, 200, 750]
database:
  path: out/example_scene.db
pretrain:
  episodes: 2000
  batch: 100
  seed: 1
report:
  dir: out
