# The vehicle starts facing north with its stern 0.3 m from the tank's south wall (the wall at x = -8 m,
# vehicles/config/tank.yaml; hull radius 0.75 m): it cannot back away 1.5 m. Still water.
name: against_the_south_wall
description: Start facing away from the tank's south wall, a hull's length from it.
start:
  frame: world
  yaw_from: frame
  x_m: -6.95
  y_m: 0.0
  z_m: 3.0
  yaw_rad: 0.0
