# The subsea panel and the intervention objects, in the panel frame P.
#
# Frame P: origin at the centre of the textured panel's face; x normal to the face pointing INTO the panel
# (the way a docked vehicle faces), y to the right as seen by that vehicle, z down. A docked vehicle's body
# axes are parallel to P's, so its yaw equals the panel's yaw.
#
# Source: the paper (Palomeras et al., IROS 2014, sec. II and Fig. 2) gives the layout (three funnels on the
# upper part around a flat textured panel; a 1/4-turn valve and a funnel-shaped hot-stab receptacle on two
# lower panels, aligned with the forearm axis of a docked vehicle) but no dimensions. The numbers below are
# this project's (docs/parameters.md, "Panel and tank"): funnel mouths of 0.14 m radius give passive
# accommodation for the paper's homing errors (about 4 cm at 1 sigma).

world_pose:              # where the panel stands in the tank (NED, m and rad)
  position_m: [6.0, 0.0, 3.0]
  yaw_rad: 0.0

texture:                 # the feature-rich panel the front camera detects
  width_m: 0.80          # along P y
  height_m: 0.60         # along P z

funnels:                 # receptacles; each a cone opening towards -x
  mouth_radius_m: 0.14
  throat_radius_m: 0.03
  depth_m: 0.20          # from the mouth (x = mouth_x_m) to the seat at the bottom of the cone
  mouth_x_m: 0.0
  centres_yz_m:          # (y, z) of each funnel axis in P
    - [-0.55, -0.20]
    - [0.55, -0.20]
    - [0.0, -0.45]

valve:                   # quarter-turn valve with three painted ends (a T-shaped handle)
  position_m: [0.28, -0.12, 0.92]
  handle_radius_m: 0.06  # painted ends at this radius, at 0, 90 and 180 deg about the valve axis
  mark_radius_m: 0.015
  mark_hsv: [5, 220, 220]   # OpenCV HSV (H in 0..179): saturated red-orange paint
  initial_angle_rad: 0.0
  turn_angle_rad: 1.5707963267948966
  engage_tolerance_m: 0.012
  stuck: false

connector:               # hot stab in a funnel-shaped receptacle; axis along P x
  position_m: [0.28, 0.12, 0.92]
  receptacle_mouth_radius_m: 0.02   # plugging tolerance (paper: the funnel absorbs errors up to 2 cm)
  unplug_distance_m: 0.08           # pull along the axis this far to unplug
  plugged: true

marker:                  # ArUco marker beside the connector (the paper used ARToolkit)
  dictionary: DICT_4X4_50
  id: 7
  size_m: 0.06
  position_m: [0.28, 0.12, 0.82]    # centre, on the lower panel's face, 10 cm above the connector
