# Ablation of the bundled dock mission (docs/results.md, "Ablation"): the dock subtree of
# missions/lib/docking.yaml without the map made again (when face_panel does not see the panel where the
# map says, the attempt fails PANEL_LOST and the retry approaches the same map). Everything else as bundled.
mission: dock_no_remap
description: The bundled dock mission without making the map again when the panel is not where it says.
subtrees:
  dock_no_remap:
    description: Find and map the panel (look, turn in place, then search near its survey position), then approach, home (guarded by the panel detection) and push; retried.
    parameters:
      attempts: {type: int, default: 3, description: docking attempts}
      panel_lost_s: {type: float, default: 2.0, description: homing aborts when the panel is unseen this long (s)}
      push_force_n: {type: float, default: 35.0, description: forward force of the push (N)}
      homing_timeout_s: {type: float, default: 90.0, description: an attempt's homing gives up after this (s)}
      mapping_timeout_s: {type: float, default: 20.0, description: the first look for the panel gives up after this (s)}
      approach_timeout_s: {type: float, default: 120.0, description: an attempt's approach gives up after this (s)}
      push_timeout_s: {type: float, default: 20.0, description: the push gives up if not seated by then (s)}
      look_s: {type: float, default: 3.0, description: each look of the search gives up after this (s)}
      panel_survey_ned_m: {type: list, default: [6.0, 0.0, 3.0], description: "where the panel was deployed (NED, m; the stub's panel.yaml pose): the search's look-out point is 4 m from it"}
    tree:
      name: Dock
      sequence:
        - phase: Mapping
          name: Find the panel
          selector:
            - name: Look
              map_panel: {timeout_s: $mapping_timeout_s}
            - name: Look wider     # the panel may be partly out of the frame: widen the view
              sequence:
                - force_success: {child: {back_away: {distance_m: 1.5}}}
                - name: Look again
                  map_panel: {timeout_s: $look_s}
            - name: Turn in place  # the panel may be behind or beside: look around, 45 deg at a time
              retry:
                attempts: 8
                child:
                  sequence:
                    - turn_by: {angle_rad: 0.785}
                    - map_panel: {timeout_s: $look_s}
            - on_failure: PANEL_NOT_FOUND   # out of the camera's range: go near where it was deployed, look around
              name: Search near the survey position
              sequence:
                - force_success: {child: {go_near: {position_ned_m: $panel_survey_ned_m, standoff_m: 4.0}}}
                - selector:
                    - map_panel: {timeout_s: $look_s}
                    - retry:
                        attempts: 8
                        child:
                          sequence:
                            - turn_by: {angle_rad: 0.785}
                            - map_panel: {timeout_s: $look_s}
        - name: Docking attempts
          retry:
            attempts: $attempts
            attempt_key: dock.attempt
            child:
              sequence:
                - phase: Approach
                  timeout:
                    timeout_s: $approach_timeout_s
                    child: {go_to_approach_waypoint: {}}
                - face_panel: {}
                - phase: Homing
                  guard:
                    condition: {key: detection.panel.age_s, op: "<", value: $panel_lost_s}
                    reason: PANEL_LOST
                    message: panel not detected during homing
                    child:
                      timeout:
                        timeout_s: $homing_timeout_s
                        child: {home: {}}
                - phase: Push
                  push: {force_n: $push_force_n, timeout_s: $push_timeout_s}
tree:
  name: Docking mission
  call: {subtree: dock_no_remap}
