include: [sim.yaml]
plugin_path: []
robot:
  plugin: mock
learner:
  plugin: database_only
track: {trajectory: line, duration_s: 1.5, rate_hz: 50}
