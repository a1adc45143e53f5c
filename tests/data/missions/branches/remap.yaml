# Map the panel, unmap it, and map it again from where the vehicle is (the default start has the panel in
# view): the second map_panel must wait for a detection, as the first did.
mission: remap
description: Map the panel, forget it, map it again.
tree:
  sequence:
    - name: First map
      map_panel: {timeout_s: 20.0}
    - forget_panel: {}
    - name: Map again
      map_panel: {timeout_s: 20.0}
