# Where things are mounted on the vehicle, in the body frame B (x forward, y starboard, z down; origin at
# the centre of mass). Source: this project's layout of a Girona 500 (about 1.5 m long, 1 m high, the
# docking probes on the upper frame, the arm and the down-looking stereo camera under the bow); the paper
# gives no dimensions.

probes_tip_m:            # one per funnel, in the same order as panel.yaml funnels.centres_yz_m
  - [0.90, -0.55, -0.20]
  - [0.90, 0.55, -0.20]
  - [0.90, 0.0, -0.45]
probe_radius_m: 0.02

# Docking geometry, as the body origin in the panel frame P with yaw = panel yaw:
docked_x_m: -0.70        # probe tips on the funnel seats (funnel mouth_x + depth - probe tip x)
docking_waypoint_x_m: -1.05  # probes "nearly inside" the funnels (paper sec. IV): tips 0.15 m before the mouths
approach_waypoint_x_m: -2.0  # "2 m in front of the panel" (paper sec. IV)

front_camera:            # forward-looking monocular camera; optical frame x right, y down, z forward
  position_m: [0.45, 0.0, -0.15]
  rpy_rad: [0.0, 0.0, 0.0]   # body-to-camera mounting offset applied after the standard optical rotation

stereo_camera:           # down-looking stereo pair; left camera pose, baseline along its optical x
  position_m: [0.60, -0.06, 0.50]
  pitch_down_rad: 0.83   # optical axis tilted from forward towards down, looking at the valve/connector
  baseline_m: 0.12

arm_base:                # ECA arm base frame: z0 (slew axis) along body x, x0 along body z (down)
  position_m: [0.20, 0.0, 0.45]
  R_body_base: [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]
