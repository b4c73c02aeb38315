# The example learner on the built-in simulated robot and cameras (the mock arm, projected
# cameras): CALFREE_PLUGIN_PATH=<its build folder> calfree pretrain -c example_learner.yaml -n 200
robot:
  plugin: mock
vision:
  plugin: projected
learner:
  plugin: example_greedy
  step_mm: 40
