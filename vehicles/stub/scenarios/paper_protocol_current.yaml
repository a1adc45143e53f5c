# The paper's docking protocol (Palomeras et al., IROS 2014, sec. VIII): "the I-AUV was teleoperated to a
# location where the intervention panel was within the camera field of view, so that the EKF-SLAM
# algorithm mapped the panel as a landmark. Next, the vehicle was placed to a random position in the water
# tank and the autonomous docking maneuver was started." This scenario is the first part: a start with
# the panel in view (3-6 m in front, within 1.5 m of its axis, heading within 0.2 rad of its bearing).
# The placement anywhere in the tank is the mission's (missions/paper_protocol.yaml: move_away with a drawn
# target), so that the filter keeps navigating while the vehicle is moved, as the teleoperated vehicle's did.
name: paper_protocol_current
description: As paper_protocol, with the tank thruster on (paper sec. VIII).
start:
  frame: panel
  yaw_from: panel_bearing
  x_m: {uniform: [-6.0, -3.0]}
  y_m: {uniform: [-1.5, 1.5]}
  z_m: {uniform: [-0.5, 0.5]}
  yaw_rad: {uniform: [-0.2, 0.2]}
currents:
  tank_thruster:
    enabled: true                  # paper: a Seaeye MCT1 beside the panel, 30-70 % of 14 kgf, re-drawn every 20 s
    setpoint_range: [0.3, 0.7]
    redraw_period_s: 20.0
