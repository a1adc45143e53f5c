# The sensitivity of the homing sigmas to the homing stop criterion: paper_protocol.yaml with 3 cm and
# 0.015 rad instead of 1 cm and 0.005 rad (docs/results.md).
# The paper's docking trials as run in the tank (Palomeras et al., IROS 2014, sec. VIII), and its docking
# procedure exactly as written in sec. IV:
#   - the panel is mapped first, with the panel in view (scenario paper_protocol.yaml);
#   - then the vehicle is "placed to a random position in the water tank": here it is driven there under
#     pose control, navigation running, to a point drawn anywhere in the tank in front of the panel where
#     the hull fits (P x -12.5..-2.5 m, y -3..3 m, z -2..1 m) with any heading;
#   - one attempt of the procedure: i) the panel is already mapped; ii) approach waypoint 2 m in front,
#     eqs. (5)-(6), reached at 0.5 m (Euclidean); iii) homing, pose control on [x, y, z, yaw] to the
#     docking waypoint, stopped by the criterion below; iv) push X = 35 N with w = 0 and yaw rate = 0.
#   - abort rule: "If during the homing procedure the panel has been detected ... the docking maneuver
#     finalizes requesting the I-AUV to push ... Otherwise, if the vision system is unable to detect the
#     panel while performing the homing procedure, this step is aborted and the vehicle returns to the
#     approaching waypoint": when homing stops, the panel must have been detected within the last
#     panel_lost_s (at the docking waypoint it is straight ahead); if not, the vehicle goes back to the
#     approach waypoint and the run ends PANEL_LOST (one attempt: no retry). Homing itself starts wherever
#     the approach left the heading (the paper has no step that turns to the panel first).
# The paper does not say when homing stops; tolerance_m / yaw_tolerance_rad / settle_s are that criterion
# (the window's mean error within tolerance on every axis; see the home behaviour), reported with the results.
mission: paper_protocol_tolerance_3cm
description: As paper_protocol.yaml with a homing stop tolerance three times wider (3 cm, 0.015 rad).
parameters:
  tolerance_m: {type: float, default: 0.03, description: "homing stops when the mean error is within this on x, y and z (m)"}
  yaw_tolerance_rad: {type: float, default: 0.015, description: homing stops when the mean yaw error is within this (rad)}
  settle_s: {type: float, default: 2.0, description: averaging window of the homing stop criterion (s)}
  panel_lost_s: {type: float, default: 2.0, description: "at the end of homing the panel must have been seen this recently (s)"}
tree:
  name: Paper protocol
  sequence:
    - phase: Mapping
      name: Map the panel
      map_panel: {timeout_s: 60}
    - phase: Placement
      name: Placed at random in the tank
      timeout:
        timeout_s: 180
        child:
          move_away:
            random: true
            x_range_m: [-12.5, -2.5]
            y_range_m: [-3.0, 3.0]
            z_range_m: [-2.0, 1.0]
            yaw_range_rad: [-3.141592653589793, 3.141592653589793]
    - name: Docking attempts
      sequence:
        - phase: Approach
          go_to_approach_waypoint: {tolerance_m: 0.5}
        - phase: Homing
          selector:
            - name: Homing with the panel detected
              sequence:
                - home: {tolerance_m: $tolerance_m, yaw_tolerance_rad: $yaw_tolerance_rad, settle_s: $settle_s}
                - name: Panel detected during homing
                  guard:
                    condition: {key: detection.panel.age_s, op: "<", value: $panel_lost_s}
                    reason: PANEL_LOST
                    message: panel not detected during homing
                    child: {succeed: {}}
            - name: Abort to the approach waypoint
              sequence:
                - go_to_approach_waypoint: {tolerance_m: 0.5}
                - fail: {reason: PANEL_LOST, message: "homing aborted (panel not detected); back at the approach waypoint"}
        - phase: Push
          push: {force_n: 35.0, timeout_s: 20}
