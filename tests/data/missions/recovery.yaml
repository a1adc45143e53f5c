mission: recovery
description: Recovery branching on a failure reason, a parallel monitor and a once-only set-up.
tree:
  sequence:
    - once:
        child: {set_blackboard: {key: setup_done, value: true}}
    - phase: Attempt
      selector:
        - timeout:
            timeout_s: 1.0
            child: {idle: }
        - on_failure: [PANEL_LOST]
          fail: {reason: UNEXPECTED, message: "this branch is for PANEL_LOST only"}
        - on_failure: TIMEOUT
          parallel:
            success: one
            children:
              - wait: {duration_s: 0.5}
              - idle:
    - reactive_sequence:
        - condition: {key: failure.last_reason, op: "==", value: TIMEOUT}
        - repeat: {times: 2, child: {succeed: }}
