# Look for the panel for a short while, and go on to the approach whether it was found or not (the
# force_success swallows map_panel's failure): the approach then meets an unmapped panel.
mission: approach_even_unmapped
description: Map the panel (failure tolerated), then approach it.
tree:
  name: Approach even unmapped
  sequence:
    - force_success:
        child: {map_panel: {timeout_s: 5}}
    - phase: Approach
      go_to_approach_waypoint: {}
