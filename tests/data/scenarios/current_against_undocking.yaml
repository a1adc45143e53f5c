# Docked in still water, then a current presses the vehicle into the panel as it starts to undock: 400 N
# to the north (into the panel), more than the two surge thrusters' 2 x 140 N backwards
# (vehicles/config/girona500.yaml), for 30 s.
name: current_against_undocking
description: Start docked; a current into the panel while undocking.
start:
  frame: panel
  yaw_from: frame
  x_m: -0.70
  y_m: 0.0
  z_m: 0.0
  yaw_rad: 0.0
faults:
  - kind: current_gust
    when: {node_started: Undocking}   # the phase of that name
    duration_s: 30.0
    params: {force_ned_n: [400.0, 0.0, 0.0]}
