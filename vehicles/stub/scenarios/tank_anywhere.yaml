# Anywhere in the tank where the vehicle fits, any heading, the panel not mapped and usually not in view:
# the bundled dock mission must search for it (missions/lib/docking.yaml). The box covers the whole tank
# in front of the panel's face (P x from -13 m, the far wall, to -1.5 m; the tank's full width and depth);
# starts outside the water (walls, floor, surface, 0.75 m hull radius) are drawn again.
# tank_anywhere_current.yaml is the same with the tank thruster on.
name: tank_anywhere
description: Anywhere in the tank in front of the panel, any heading; the panel is usually out of view.
start:
  frame: panel
  yaw_from: frame
  x_m: {uniform: [-13.0, -1.5]}
  y_m: {uniform: [-4.0, 4.0]}
  z_m: {uniform: [-2.5, 1.5]}
  yaw_rad: {uniform: [-3.141592653589793, 3.141592653589793]}
