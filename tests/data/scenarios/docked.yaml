# The vehicle starts docked in the panel (probes on the funnel seats), in still water: for testing the
# manipulation on its own.
name: docked
description: Start docked in the panel, still water.
imperfections: false     # the nominal plant and sensors: the manipulation's own accuracy is under test
start:
  frame: panel
  yaw_from: frame
  x_m: -0.70
  y_m: 0.0
  z_m: 0.0
  yaw_rad: 0.0
