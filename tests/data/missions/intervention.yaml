mission: intervention
description: Dock, do the work, undock, redock with the same dock subtree, as in the paper's timeline.
parameters:
  attempts: {type: int, default: 2, description: docking attempts per docking}
  work_s: {type: float, default: 1.5, description: time spent on the valve (s)}
include: [lib/docking.yaml]
tree:
  name: Intervention
  sequence:
    - phase: Docking
      call: {subtree: dock, args: {attempts: $attempts, tag: docked_once}}
    - phase: Valve
      timeout:
        timeout_s: 30
        child: {wait: {duration_s: $work_s}}
    - phase: Redocking
      name: Redock
      call: {subtree: dock, args: {attempts: 1, push_s: 0.5, tag: docked_twice}}
    - condition:
        all:
          - {key: blackboard.docked_once, op: "==", value: true}
          - {key: blackboard.docked_twice, op: "==", value: true}
    - log: {message: "$$0 is a literal dollar"}
