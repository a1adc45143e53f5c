# The front camera goes dark for 6 s while the vehicle homes (the first docking of seed 1 reaches homing
# at about 12 s): the guard around `home` must abort, the retry must go back to the approach waypoint and
# the second attempt must dock.
name: front_blackout_during_homing
start:
  x_m: -3.2
  y_m: 0.4
  z_m: 0.2
  yaw_rad: 0.0
faults:
  - {kind: camera_blackout, at_s: 14.0, duration_s: 6.0, params: {camera: front}}
