# A side current strikes as the push starts: 150 N to the east (the panel faces north, so to the
# vehicle's right) for 30 s, more than the push holds against (the push controls surge force, heave and
# yaw, not sway), so the probes are pushed off the funnels and never seat.
name: side_current_during_push
description: A strong side current during the docking push.
faults:
  - kind: current_gust
    when: {node_started: Push}
    duration_s: 30.0
    params: {force_ned_n: [0.0, 150.0, 0.0]}
