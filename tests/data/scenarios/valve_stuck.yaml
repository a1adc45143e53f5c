# The valve will not turn (seized): the turn must fail with VALVE_STUCK, the arm retreat and the vehicle
# undock.
name: valve_stuck
description: Default start in still water; the valve is stuck for the whole run.
faults:
  - kind: valve_stuck
    at_s: 0.0
