# The intervention subtrees of the full mission (missions/triton.yaml), Palomeras et al., IROS 2014,
# secs. V-VII, written as subtrees of small arm behaviours (behaviours/arm_motion.py, arm_sensing.py), so
# that every step shows in `iauv show`, traces and coverage, and can trigger scenario faults.
#
# Each manipulation (turn_valve, unplug, plug) is a `try`: any failure, or a halt, runs its cleanup, which
# retreats the tool along the object's axis to the pre-manipulation waypoint. The two interventions run
# while docked: the manipulation in a parallel beside hold_docked (the panel has no latch, so the vehicle
# keeps pushing; hold_docked fails with PUSHED_OUT if the probes leave the funnels, which halts the
# manipulation and stops the arm). Their own cleanup then stows the arm and backs the vehicle out.
#
# Waypoints are offsets along the detected object's axis (x into the panel; negative: in front of it).
# The paper gives the procedure but no distances; the defaults below are this project's choices (the
# objects' geometry is vehicles/config/panel.yaml's):
#   - pre-manipulation waypoints 0.10 m in front of the object: far enough to clear the handle, near
#     enough to keep the jaw marker in the stereo camera's view;
#   - the stab's handle is taken 0.05 m in front of the receptacle's mouth: the middle of the 0.10 m
#     handle (as designed; the stub's truth is intervention.yaml world.grasp_offset_m);
#   - unplugging pulls 0.10 m: panel.yaml's unplug_distance_m 0.08 plus a 0.02 m margin;
#   - plugging approaches with the stab's tip 0.05 m clear of the mouth (0.05 + 0.08 + 0.05 = 0.18 m in
#     front of the seat) and inserts 0.14 m, aiming 0.01 m past the seat so that the stab bottoms out on
#     the way; the arm stopping within 0.018 m of that aim (the overshoot plus 8 mm for the few-mm grasp
#     and estimate errors; a stab against the panel face beside the funnel stops 8 cm out) is plugged;
#   - the valve's turn is panel.yaml's turn_angle_rad (a quarter turn), asked with 0.1 rad more so that it
#     ends against the valve's stop (where the jaw stalls) rather than 1-2 deg short of it by the jaw
#     angle's estimate and tolerance;
#   - after the release the tool retreats 0.10 m; a waypoint not reached in 60 s fails.
description: Fixed-base manipulation subtrees (valve turning, unplugging, plugging) with a safe retreat.
subtrees:
  turn_valve:
    description: Pre-manipulation waypoint, servo check, on the handle, turn, retreat, check the valve's angle.
    parameters:
      require_servoing: {type: bool, default: false, description: fail (NO_SERVOING) when the jaw marker is not seen}
      approach_offset_m: {type: float, default: -0.10, description: pre-manipulation waypoint along the valve's axis (m)}
      turn_angle_rad: {type: float, default: 1.5707963267948966, description: the valve's turn (rad)}
      overturn_rad: {type: float, default: 0.1, description: "asked beyond the turn, to end against the valve's stop (rad)"}
      turn_timeout_s: {type: float, default: 15.0, description: the turn must be done by then (s)}
      verify_timeout_s: {type: float, default: 5.0, description: how long to look for the turned valve (s)}
    tree:
      name: Turn valve
      try:
        body:
          name: Valve turn steps
          sequence:
            - name: Valve pre-manipulation
              move_arm_to: {object: valve, offset_m: $approach_offset_m, approach: true, jaw_angle_rad: 0.0}
            - name: Servo check before the valve
              check_servoing: {require: $require_servoing}
            - name: Valve manipulation
              move_arm_to: {object: valve, offset_m: 0.0, approach: false, jaw_angle_rad: null}
            - name: Servo check on the valve
              check_servoing: {require: $require_servoing}
            - name: Turn
              rotate_jaw: {angle_rad: $turn_angle_rad, overturn_rad: $overturn_rad, stall_reason: VALVE_STUCK,
                           timeout_s: $turn_timeout_s}
            - name: Valve retreat
              move_arm_to: {object: valve, offset_m: $approach_offset_m, approach: false, jaw_angle_rad: null}
            - name: Valve check
              check_valve_angle: {turned_by_rad: $turn_angle_rad, timeout_s: $verify_timeout_s}
        cleanup:
          name: Valve retreat after failure
          move_arm_to: {object: valve, offset_m: $approach_offset_m, approach: false, jaw_angle_rad: null}

  unplug:
    description: Jaw open, pre-grasp waypoint, servo check, grasp the stab's handle, pull it out along its axis.
    parameters:
      require_servoing: {type: bool, default: false, description: fail (NO_SERVOING) when the jaw marker is not seen}
      pre_grasp_offset_m: {type: float, default: -0.15, description: pre-manipulation waypoint along the stab's axis (m)}
      grasp_offset_m: {type: float, default: -0.05, description: the handle's grasp point along the stab's axis (m)}
      pull_along_axis_m: {type: float, default: -0.10, description: "the pull-out along the stab's axis (m; negative: out)"}
    tree:
      name: Unplug connector
      try:
        body:
          name: Unplug steps
          sequence:
            - name: Open jaw
              set_jaw: {closed: false}
            - name: Connector pre-grasp
              move_arm_to: {object: connector, offset_m: $pre_grasp_offset_m, approach: true, jaw_angle_rad: 0.0}
            - name: Servo check before the handle
              check_servoing: {require: $require_servoing}
            - name: Connector grasp
              move_arm_to: {object: connector, offset_m: $grasp_offset_m, approach: false, jaw_angle_rad: null}
            - name: Servo check on the handle
              check_servoing: {require: $require_servoing}
            - name: Grasp
              set_jaw: {closed: true}
            - name: Pull out
              move_along_tool: {object: connector, distance_m: $pull_along_axis_m}
        cleanup:
          name: Connector retreat after failure
          move_arm_to: {object: connector, offset_m: $pre_grasp_offset_m, approach: false, jaw_angle_rad: null}

  plug:
    description: Holding the stab, approach the receptacle, servo check, insert until seated, release, retreat.
    parameters:
      require_servoing: {type: bool, default: false, description: fail (NO_SERVOING) when the jaw marker is not seen}
      pre_plug_offset_m: {type: float, default: -0.18, description: approach waypoint along the receptacle's axis (m)}
      insertion_m: {type: float, default: 0.14, description: insertion along the axis from the approach waypoint (m)}
      seated_margin_m: {type: float, default: 0.018, description: bottoming out this close to the insertion's end is plugged (m)}
      insert_timeout_s: {type: float, default: 20.0, description: the insertion must be done by then (s)}
      retreat_offset_m: {type: float, default: -0.15, description: waypoint along the axis after the release (m)}
    tree:
      name: Plug connector
      try:
        body:
          name: Plug steps
          sequence:
            - name: Pre-plug
              move_arm_to: {object: connector, offset_m: $pre_plug_offset_m, approach: true, jaw_angle_rad: 0.0}
            - name: Servo check before plugging
              check_servoing: {require: $require_servoing}
            - name: Insert
              move_along_tool: {object: connector, distance_m: $insertion_m, contact_margin_m: $seated_margin_m,
                                blocked_reason: NOT_PLUGGED, timeout_reason: NOT_PLUGGED,
                                timeout_s: $insert_timeout_s}
            - name: Release
              set_jaw: {closed: false}
            - name: Plug retreat
              move_arm_to: {object: connector, offset_m: $retreat_offset_m, approach: false, jaw_angle_rad: null}
        cleanup:
          name: Back out holding the stab
          move_arm_to: {object: connector, offset_m: $pre_plug_offset_m, approach: false, jaw_angle_rad: null}

  turn_and_unplug:
    description: Initialise the arm, detect the valve and the connector, turn the valve, unplug the hot stab.
    parameters:
      require_servoing: {type: bool, default: false, description: fail when the jaw marker is never seen}
    tree:
      name: First intervention
      try:
        body:
          name: While docked
          parallel:
            success: one
            children:
              - hold_docked: {}
              - name: Valve and connector
                sequence:
                  - name: Panel detector off
                    set_detectors: {panel: false}       # docked, the front camera is too close to see it
                  - phase: Arm initialisation
                    name: Arm initialisation
                    sequence:
                      - initialise_arm: {}
                      - name: Calibration pose               # the jaw marker in clear view (arm.yaml)
                        move_joints: {pose: calibration}
                      - name: Camera calibration             # eq. 12: ^bM_c from the jaw marker
                        selector:
                          - name: Calibrate with the jaw marker
                            calibrate_camera: {views: 3}
                          - on_failure: NOT_DETECTED          # no marker: the mounting's ^bM_c stays
                            name: Keep the mounting calibration
                            log: {message: "camera calibration skipped: jaw marker not seen", level: warning}
                      - name: Ready pose
                        move_joints: {pose: ready}
                  - phase: Object detection
                    detect_objects: {objects: [valve, connector]}
                  - phase: Valve turn
                    call: {subtree: turn_valve, args: {require_servoing: $require_servoing}}
                  - phase: Unplug
                    call: {subtree: unplug, args: {require_servoing: $require_servoing}}
                  - name: Stow with connector
                    stow_arm: {}
                  - name: Panel detector on
                    set_detectors: {panel: true}
        cleanup:
          name: Safe retreat
          sequence:
            - name: Panel detector on
              set_detectors: {panel: true}
            - name: Retreat arm
              stow_arm: {keep_docked: true}
            - name: Back out
              undock: {}

  plug_back:
    description: Detect the receptacle again after redocking and plug the hot stab, retrying the insertion.
    parameters:
      require_servoing: {type: bool, default: false, description: fail when the jaw marker is never seen}
      plug_attempts: {type: int, default: 2, description: insertion attempts}
    tree:
      name: Second intervention
      try:
        body:
          name: While redocked
          parallel:
            success: one
            children:
              - hold_docked: {}
              - name: Connector
                sequence:
                  - name: Panel detector off
                    set_detectors: {panel: false}
                  - phase: Receptacle detection
                    detect_objects: {objects: [connector]}
                  - phase: Plug
                    name: Plug attempts
                    retry:
                      attempts: $plug_attempts
                      attempt_key: plug.attempt
                      child:
                        call: {subtree: plug, args: {require_servoing: $require_servoing}}
                  - name: Stow arm
                    stow_arm: {}
                  - name: Panel detector on
                    set_detectors: {panel: true}
        cleanup:
          name: Safe retreat
          sequence:
            - name: Panel detector on
              set_detectors: {panel: true}
            - name: Retreat arm
              stow_arm: {keep_docked: true}
            - name: Back out
              undock: {}
