mission: basic
description: Settle, then try a docking stand-in that may fail and recover.
parameters:
  settle_s: {type: float, default: 2.0, description: time to settle before starting (s)}
  attempts: {type: int, default: 2, description: attempts of the flaky step}
subtrees:
  settle:
    parameters:
      seconds: {type: float, default: 1.0}
    tree:
      wait: {duration_s: $seconds}
tree:
  sequence:
    - call: {subtree: settle, args: {seconds: $settle_s}}
      phase: Settling
    - name: Work
      phase: Working
      selector:
        - retry:
            attempts: $attempts
            child:
              fail: {reason: PANEL_LOST, message: panel not detected during homing}
        - on_failure: PANEL_LOST
          sequence:
            - log: {message: recovering}
            - set_blackboard: {key: recovered, value: true}
    - condition: {key: blackboard.recovered, op: "==", value: true}
