# Docking subtrees built from generic behaviours only: a stand-in for the docking procedure of
# Palomeras et al. (IROS 2014, sec. IV) with the same shape: approach, homing guarded by the panel
# detection, push; on failure, back off.
description: Docking stand-in used by the executive's tests.
include: [common.yaml]
subtrees:
  dock:
    description: Approach, home and push; retried; writes the attempt number to the blackboard.
    parameters:
      attempts: {type: int, default: 3, description: docking attempts}
      push_s: {type: float, default: 1.0, description: push duration (s)}
      tag: {type: str, description: blackboard key recording that this docking finished}
    tree:
      name: Dock
      retry:
        attempts: $attempts
        attempt_key: dock.attempt
        child:
          try:
            body:
              sequence:
                - phase: Approach
                  wait: {duration_s: 0.5}
                - phase: Homing
                  guard:
                    condition: {key: nav.depth_m, op: "<", value: 20}
                    reason: PANEL_LOST
                    message: panel not detected during homing
                    child: {wait: {duration_s: 0.5}}
                - phase: Push
                  wait: {duration_s: $push_s}
                - call: {subtree: mark, args: {key: $tag}}
            cleanup:
              call: {subtree: back_off}
