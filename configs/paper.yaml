# The paper's settings (Robot Control Using 2D Visual Information Via Database): the 13 x 20
# grid, SPSA with c = 30 and alpha = 2.0, and the three movement patterns (neighbour_spsa).
#
# Units: the paper gives c and alpha without units; its arm is commanded in mm, so c = 30 mm and
# alpha = 2.0 mm^2/px here (the gradient estimate (J+ - J)/c is px/mm, alpha times it is a move
# in mm). Its end condition J < 500 is in the units of its image processor (finer than our
# pixels); stop_J is in px of the configured cameras, and 50 px is what two 320 x 240 cameras
# allow when the white tip marker touches the red ball. Expect slower convergence than with the
# tuned defaults of sim.yaml: with alpha = 2.0 the steps are small for J in px.
include: sim.yaml
cameras:
  grid: {rows: 13, cols: 20}
database:
  answer: mean          # the paper's cell mean (sim.yaml: the local affine model)
learner:
  plugin: neighbour_spsa
  stop_J: 50
  stop_ball: 0          # the paper's fixed end condition
  db_corrections: 0     # the paper's one database move, then SPSA
  spsa:
    c_mm: 30
    alpha: 2.0
    decay: false
    max_step_mm: 0
