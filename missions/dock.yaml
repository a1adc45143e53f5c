# Autonomous docking into the subsea panel (Palomeras et al., IROS 2014, sec. IV):
# i) detect and map the panel, ii) approach a waypoint 2 m in front of it (eqs. 5-6), iii) home to the
# docking waypoint with pose control on [x, y, z, yaw], iv) push at 35 N until the probes are seated.
# If the panel is not detected during homing, homing is aborted and the vehicle goes back to the
# approach waypoint (the guard below fails, the retry starts a new attempt from the approach). If the
# panel is not in view where the map says after the approach, the map is made again (lib/docking.yaml).
mission: dock
description: Detect and map the panel, approach, home and push into the funnels; abort and retry.
parameters:
  attempts: {type: int, default: 3, description: docking attempts before giving up}
  panel_lost_s: {type: float, default: 2.0, description: homing aborts when the panel is unseen this long (s)}
  push_force_n: {type: float, default: 35.0, description: forward force of the final push (N)}
include: [lib/docking.yaml]
tree:
  name: Docking mission
  call: {subtree: dock, args: {attempts: $attempts, panel_lost_s: $panel_lost_s, push_force_n: $push_force_n}}
