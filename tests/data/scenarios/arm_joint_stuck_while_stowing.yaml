# Docked in still water; the arm's second joint (index 1, the ECA's joint 2) sticks for 12 s as stow_arm
# starts: the retreat cannot be done within its 10 s and is skipped; the arm folds once the joint moves.
name: arm_joint_stuck_while_stowing
description: Start docked; an arm joint stuck while the arm stows.
start:
  frame: panel
  yaw_from: frame
  x_m: -0.70
  y_m: 0.0
  z_m: 0.0
  yaw_rad: 0.0
faults:
  - kind: arm_joint_stuck
    when: {node_started: stow_arm}
    duration_s: 12.0
    params: {joint: 1}
