# From a docked start: back out of the dock (1 m in at most 10 s).
mission: undock
description: Undock from a docked start.
tree:
  phase: Undocking
  undock: {distance_m: 1.0, timeout_s: 10.0}
