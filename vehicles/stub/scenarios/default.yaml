# The paper's docking trials without current (Palomeras et al., IROS 2014, sec. VIII): the vehicle starts at
# a random position in front of the panel, with the panel in the front camera's field of view.
name: default
description: Random start 3-5 m in front of the panel, still water, no faults.
seed: 1

start:
  frame: panel              # x, y, z in the panel frame P (x into the panel, y right, z down)
  yaw_from: panel_bearing   # yaw 0 = looking straight at the panel from wherever the vehicle is
  x_m: {uniform: [-5.0, -3.0]}
  y_m: {uniform: [-1.0, 1.0]}
  z_m: {uniform: [-0.5, 0.5]}
  yaw_rad: {uniform: [-0.2, 0.2]}

currents:
  constant_ned_mps: [0.0, 0.0, 0.0]
