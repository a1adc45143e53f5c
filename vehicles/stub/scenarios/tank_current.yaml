# The paper's docking trials with current (Palomeras et al., IROS 2014, sec. VIII): a Seaeye MCT1 thruster
# beside the panel, its setpoint re-drawn every 20 s uniformly in 30-70 % of its 14 kgf maximum thrust
# (where it stands and how its jet spreads: vehicles/config/tank.yaml, thruster).
name: tank_current
description: Random start in front of the panel with the tank thruster making current, a slight drift, and noisier DVL.
seed: 2

start:
  frame: panel
  x_m: {uniform: [-5.0, -3.0]}
  y_m: {mean: 0.0, std: 0.5}
  z_m: {uniform: [-0.5, 0.5]}
  yaw_rad: {mean: 0.0, std: 0.1}

currents:
  constant_ned_mps: [0.0, 0.02, 0.0]   # a slow drift across the tank
  tank_thruster:
    enabled: true
    setpoint_range: [0.3, 0.7]
    redraw_period_s: 20.0

sensors:
  dvl: {velocity_std_mps: 0.005}
