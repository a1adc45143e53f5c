# Starts drawn over the tank (Palomeras et al., IROS 2014, sec. VIII: "placed at a random position in the
# water tank" with the panel in the front camera's field of view), still water. The 1,000-docking campaign
# of docs/results.md alternates this file with tank_wide_current.yaml.
name: tank_wide
description: Start anywhere 2.5-5.5 m in front of the panel, across the tank width (6 m), 1 m above to 1 m below the panel centre.
start:
  frame: panel
  yaw_from: panel_bearing
  x_m: {uniform: [-5.5, -2.5]}
  y_m: {uniform: [-3.0, 3.0]}
  z_m: {uniform: [-1.0, 1.0]}
  yaw_rad: {uniform: [-0.3, 0.3]}
currents:
  constant_ned_mps: [0.0, 0.0, 0.0]
