# Map the panel, unmap it, and map it again from where the vehicle is (the default start has the panel in
# view): the second map_panel must wait for a detection, as the first did. The two are phases, so that a
# run's summary (iauv run --json) gives their times where there is no log (over ROS).
mission: remap
description: Map the panel, forget it, map it again.
tree:
  sequence:
    - phase: Mapping
      name: First map
      map_panel: {timeout_s: 20.0}
    - forget_panel: {}
    - phase: Mapping again
      name: Map again
      map_panel: {timeout_s: 20.0}
