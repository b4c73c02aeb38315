# Loads the example plugin: CALFREE_PLUGIN_PATH=<its build folder> calfree move -c example.yaml --by 10,0,0
robot:
  plugin: example_point
  noise_mm: 0.0
