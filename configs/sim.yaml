# calfree's embedded default: the simulated PA-10 with rendered hand-eye cameras and the
# paper's three movement patterns. `calfree check` prints every key with its default;
# docs/config.md documents each one.
robot:
  plugin: mock
vision:
  plugin: projected
learner:
  plugin: neighbour_spsa
cameras:
  width: 320
  height: 240
  grid: {rows: 13, cols: 20}
database:
  path: out/calfree.db
