# another arm (issue 15): a UR5-like arm that ends in a bare tool flange, no marker
# (tests/robots/bullet_pa10/ur_arm.urdf). The backend adds the white marker 100 mm in front of
# the flange (tip_offset_mm along the flange axis); the cameras ride on the flange (tool0), where
# they are relative to the marker on the default's PA-10. The arm reaches 850 mm, less than the
# PA-10: home, the target box, the workspace and the ball's circle are nearer the base.
include: ../../configs/sim.yaml
robot:
  model: ../robots/bullet_pa10/ur_arm.urdf
  tip_link: tool0
  tip_offset_mm: [0, 0, 100]
  mount_link: tool0
  # tip at (400, 0, 450) mm, tool along +x, elbow up behind the shoulder
  home_deg: [-30.0912, -26.0177, 133.1791, -107.1614, -59.9088, 0]
  workspace: {min_mm: [350, -250, 250], max_mm: [800, 250, 650]}
  # lowered below the wrist's lowest reach
  table: {max_mm: [1150, 600, 150]}
  target: {position_mm: [600, 0, 450]}
cameras:
  # mount frame: the flange (tool0), axes as the base's at home; the marker 100 mm ahead (+x)
  a: {position_mm: [-50, 100, 80], look_at_mm: [400, 0, 0]}
  b: {position_mm: [-50, -100, 80], look_at_mm: [400, 0, 0]}
targets:
  # 200 x 300 x 200 mm ahead of the tool, in reach with the tool held along +x
  min_mm: [500, -150, 350]
  max_mm: [700, 150, 550]
track:
  center_mm: [600, 0, 450]
  radius_mm: 50
