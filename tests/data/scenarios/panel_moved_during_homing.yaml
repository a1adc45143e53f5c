# The panel moves 0.3 m to the side and turns by 0.1 rad 1 s into the homing: its detections keep
# disagreeing with the map, the filter maps it again (estimators/ekf.yaml, remap_after_rejections) and the
# docking must then succeed.
name: panel_moved_during_homing
faults:
  - {kind: panel_moved, when: {node_started: Homing, after_s: 1.0},
     params: {delta_position_m: [0.0, 0.3, 0.0], delta_yaw_rad: 0.1}}
