# From a docked start: initialise the arm, bring the tool to the valve's pre-manipulation waypoint, then
# stow the arm (retreat along the arm base's z axis, fold).
mission: stow
description: Initialise the arm, move it to the valve, stow it, from a docked start.
tree:
  name: Arm
  sequence:
    - initialise_arm: {}
    - detect_objects: {objects: [valve]}
    - move_arm_to: {object: valve, offset_m: -0.10, approach: true}
    - stow_arm: {}
