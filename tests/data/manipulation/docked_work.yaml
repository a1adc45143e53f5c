# The manipulation alone, from a vehicle that starts docked (tests/data/scenarios/docked.yaml): initialise
# the arm, turn the valve, unplug the hot stab and plug it back with the bundled subtrees
# (missions/lib/intervention.yaml, copied beside this file by the tests), keeping the vehicle docked.
mission: docked_work
description: Valve turn, unplug and plug from a docked start.
parameters:
  require_servoing: {type: bool, default: false, description: fail when the jaw marker is never seen}
include: [lib/intervention.yaml]
tree:
  name: Docked work
  parallel:
    success: one
    children:
      - hold_docked: {}
      - sequence:
          - initialise_arm: {}
          - move_joints: {pose: ready}
          - detect_objects: {}
          - call: {subtree: turn_valve, args: {require_servoing: $require_servoing}}
          - call: {subtree: unplug, args: {require_servoing: $require_servoing}}
          - call: {subtree: plug, args: {require_servoing: $require_servoing}}
          - stow_arm: {}
