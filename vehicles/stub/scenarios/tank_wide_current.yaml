# As tank_wide.yaml, with the paper's current-making thruster beside the panel (sec. VIII: a Seaeye MCT1,
# its setpoint re-drawn every 20 s uniformly in 30-70 % of its 14 kgf).
name: tank_wide_current
description: Start anywhere 2.5-5.5 m in front of the panel, across the tank width, with the tank thruster on.
start:
  frame: panel
  yaw_from: panel_bearing
  x_m: {uniform: [-5.5, -2.5]}
  y_m: {uniform: [-3.0, 3.0]}
  z_m: {uniform: [-1.0, 1.0]}
  yaw_rad: {uniform: [-0.3, 0.3]}
currents:
  constant_ned_mps: [0.0, 0.0, 0.0]
  tank_thruster:
    enabled: true
    setpoint_range: [0.3, 0.7]
    redraw_period_s: 20.0
