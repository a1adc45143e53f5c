# The manipulation alone, from a vehicle that starts docked (tests/data/scenarios/docked.yaml): initialise
# the arm, turn the valve, unplug the hot stab and plug it back, keeping the vehicle docked throughout.
mission: docked_work
description: Valve turn, unplug and plug from a docked start.
parameters:
  require_servoing: {type: bool, default: false, description: fail when the jaw marker is never seen}
tree:
  name: Docked work
  parallel:
    success: one
    children:
      - hold_docked: {}
      - sequence:
          - initialise_arm: {}
          - detect_objects: {}
          - name: Turn valve
            turn_valve: {require_servoing: $require_servoing}
          - name: Unplug connector
            unplug: {require_servoing: $require_servoing}
          - name: Plug connector
            plug: {require_servoing: $require_servoing}
          - stow_arm: {}
