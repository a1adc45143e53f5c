# A start close to the panel and well above it: the panel is partly out of the front camera's frame, so
# the first look finds nothing; backing away widens the view and the second look maps it.
name: panel_partly_out_of_view
start:
  x_m: -2.8
  y_m: 0.0
  z_m: -0.95
  yaw_rad: 0.0
