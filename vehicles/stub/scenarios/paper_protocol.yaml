# The paper's docking protocol (Palomeras et al., IROS 2014, sec. VIII): "the I-AUV was teleoperated to a
# location where the intervention panel was within the camera field of view, so that the EKF-SLAM
# algorithm mapped the panel as a landmark. Next, the vehicle was placed to a random position in the water
# tank and the autonomous docking maneuver was started." This scenario is the first part: a start with
# the panel in view (3-6 m in front, within 1.5 m of its axis, heading within 0.2 rad of its bearing).
# The placement anywhere in the tank is the mission's (missions/paper_protocol.yaml: move_away with a drawn
# target), so that the filter keeps navigating while the vehicle is moved, as the teleoperated vehicle's did.
# Still water; paper_protocol_current.yaml is the same with the tank thruster on (6 of the paper's 12 runs).
name: paper_protocol
description: Start with the panel in view to map it (paper sec. VIII); still water.
start:
  frame: panel
  yaw_from: panel_bearing
  x_m: {uniform: [-6.0, -3.0]}
  y_m: {uniform: [-1.5, 1.5]}
  z_m: {uniform: [-0.5, 0.5]}
  yaw_rad: {uniform: [-0.2, 0.2]}
