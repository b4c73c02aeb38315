# The paper's own settings and a rig at the paper's scale (Robot Control Using 2D Visual
# Information Via Database). docs/paper.md gives the reason for every choice and what
# `bash scripts/paper.sh` measures with it; in short:
#
# - Rig: the two cameras ride behind and above the tip, 200 mm apart, and look past it, so the
#   tip sits low in both images and targets ahead appear above it, as in Fig. 2 and Table 1.
#   Targets lie 40-120 mm ahead of the tip, within 40 mm to either side and -20..50 mm in
#   height: at most 140 mm from the tip, like Table 1's deviations (about 60 mm). A cell of the
#   13 x 20 grid is 8-14 mm there (11 mm at the centre of the region).
# - Units: the paper's c = 30, alpha = 2.0 and J < 500 unchanged, in its units. One J unit is
#   0.16 px: J < 500 is J < 80 px, the sum of the ball's image radii in A and B when the tip
#   reaches it (r_A + r_B = 78-80 px here), the physical "arrived". One length unit is 0.5 mm:
#   c = 30 is a 15 mm perturbation, and the constant-gain step alpha (dJ/c) is about 6 mm here,
#   small enough for the SPSA to end inside J < 500 (docs/paper.md has the sweep).
# - Learning as in Fig. 7: one target after another on one worker, each episode reads the
#   database the previous one left (pretrain.batch 1, threads 1), the three patterns
#   (neighbour_spsa), the cell mean as the answer, one database move, constant gains.
include: sim.yaml
cameras:
  grid: {rows: 13, cols: 20}
  a: {position_mm: [-120, 100, 70], look_at_mm: [70, 0, 10], fov_deg: 40}
  b: {position_mm: [-120, -100, 70], look_at_mm: [70, 0, 10], fov_deg: 40}
targets:
  # home tip (450, 0, 600) plus 40..120 ahead, -40..40 across, -20..50 high
  min_mm: [490, -40, 580]
  max_mm: [570, 40, 650]
database:
  path: out/paper/paper.db
  answer: mean          # the paper's cell mean (sim.yaml: the local affine model)
learner:
  plugin: neighbour_spsa
  J_unit_px: 0.16       # J in the paper's image units: J < 500 is J < 80 px
  length_unit_mm: 0.5   # c and moves in the paper's arm units: c = 30 is 15 mm
  stop_J: 500           # the paper's end condition
  stop_ball: 0          # the paper's fixed end condition
  db_corrections: 0     # the paper's one database move, then SPSA
  # every position visited on a converged episode's way also yields a datum: the paper's
  # database is "redeemed for every movement" (Fig. 7), and tracking needs data near the goal
  learn_visited: true
  max_iterations: 100
  spsa:
    c_mm: 30            # in length units (15 mm)
    alpha: 2.0          # in length units^2 / J unit
    decay: false        # the paper's constant gains
    max_step_mm: 0      # no step limit in the paper
pretrain:
  episodes: 1500
  batch: 1              # online: every episode sees the data of the ones before it
  threads: 1
eval:
  targets: 200
track:
  # section V: the white marker pursues the red ball from the database built with c = 30, alpha = 2.0
  on_miss: neighbour   # the nearest datum in the search area (on_miss: learner: docs/paper.md)
  aim: 0               # the database's own goal (the default aims 0.6 ball radii past it)
  remember_tip: false  # a hidden marker is a lost view (default: where the camera last saw it)
  trajectory: circle
  center_mm: [530, 0, 615]
  radius_mm: 30
  speed_mm_s: 25
report:
  dir: out/paper
