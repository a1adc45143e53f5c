# The intervention subtrees of the full mission (missions/triton.yaml), Palomeras et al., IROS 2014,
# secs. V-VII. Each runs while docked: the manipulation in a parallel beside hold_docked (the panel has no
# latch, so the vehicle keeps pushing; hold_docked fails with PUSHED_OUT if the probes leave the funnels,
# which halts the manipulation and stops the arm). Any failure, or a halt, runs the cleanup: the arm
# retreats and stows first, then the vehicle backs out of the dock.
description: Fixed-base manipulation subtrees (valve turning, unplugging, plugging) with a safe retreat.
subtrees:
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
                    initialise_arm: {}
                  - phase: Object detection
                    detect_objects: {objects: [valve, connector]}
                  - phase: Valve turn
                    name: Turn valve
                    turn_valve: {require_servoing: $require_servoing}
                  - phase: Unplug
                    name: Unplug connector
                    unplug: {require_servoing: $require_servoing}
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
                        name: Plug connector
                        plug: {require_servoing: $require_servoing}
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
