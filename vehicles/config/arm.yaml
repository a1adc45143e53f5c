# The ECA / CSIP ARM 5E manipulator: 4 DoF (slew, shoulder, elbow, jaw rotation) plus a jaw.
#
# Angles in rad, lengths in m, speeds in rad/s. Sources:
# - DH table, limits, minimum commanded speeds: the IRSLab arm5e model (docs/parameters.md, "Arm").
# - Everything marked "this project's choice" is not given by the paper or the arm5e model; the reason is
#   given beside it.
#
# Standard Denavit-Hartenberg: T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), with
# theta_i = q_i + theta_offset_rad. The base frame is mounted as vehicles/config/layout.yaml arm_base
# (z0 = slew axis along body x, x0 along body z).

joints:
  - name: slew
    init_limit: lower                 # initialisation (paper sec. VI) presses the joint against this limit
    a_m: 0.08052                      # docs/parameters.md, "Arm"
    alpha_rad: 1.5707963267948966     # pi/2, docs/parameters.md
    d_m: 0.0
    theta_offset_rad: 0.0
    lower_rad: -1.5707963267948966    # -90 deg, docs/parameters.md
    upper_rad: 0.5235987755982988     # +30 deg, docs/parameters.md
    min_speed_radps: 0.06             # docs/parameters.md: the drivers do not move slower than this
    max_speed_radps: 0.3              # this project's choice: a slow electric arm (ECA gives no figure)
    deadband_radps: 0.01              # this project's choice: smaller commands are read as "stop"
    link_radius_m: 0.06               # this project's choice: capsule of the slew housing (occlusion)
    piston:                           # linear piston between two pivots (law of cosines); this project's
      pivot_a_m: 0.12                 #   choice of geometry (ECA gives none), chosen so that the driver's
      pivot_b_m: 0.03                 #   linear count-to-angle law errs by about 1-2 deg at the ends of
      psi_at_mid_rad: 1.318116071652818  # the range and hundredths of a degree in the middle, i.e. 1-3 cm
      swing_ratio: 0.4                #   at the tool near the workspace edges and a few mm in the middle
      direction: -1                   #   (paper sec. VI). psi_at_mid = acos(b / a), L's inflection point.
  - name: shoulder
    init_limit: lower
    a_m: 0.44278
    alpha_rad: 0.0
    d_m: 0.0
    theta_offset_rad: 0.1392772743091475  # 7.98 deg, docs/parameters.md
    lower_rad: 0.0                    # 0 deg
    upper_rad: 1.5707963267948966     # 90 deg
    min_speed_radps: 0.06
    max_speed_radps: 0.3
    deadband_radps: 0.01
    link_radius_m: 0.045              # this project's choice: upper-arm tube
    piston:                           # as joint 1; the shoulder's range is smaller, so a larger swing
      pivot_a_m: 0.12
      pivot_b_m: 0.03
      psi_at_mid_rad: 1.318116071652818
      swing_ratio: 0.5
      direction: 1
  - name: elbow
    init_limit: lower
    a_m: -0.083
    alpha_rad: 1.5707963267948966
    d_m: 0.0
    theta_offset_rad: 1.9722220547535925  # 113 deg, docs/parameters.md
    lower_rad: 0.0                    # 0 deg
    upper_rad: 2.0943951023931953     # 120 deg
    min_speed_radps: 0.06
    max_speed_radps: 0.3
    deadband_radps: 0.01
    link_radius_m: 0.045              # this project's choice: elbow block
    piston:                           # as joint 1
      pivot_a_m: 0.12
      pivot_b_m: 0.03
      psi_at_mid_rad: 1.318116071652818
      swing_ratio: 0.4
      direction: 1
  - name: jaw_rotate
    init_limit: lower
    a_m: 0.0
    alpha_rad: 0.0
    d_m: 0.49938                      # docs/parameters.md: from the elbow to the jaw
    theta_offset_rad: 0.0
    lower_rad: -3.141592653589793     # -180 deg
    upper_rad: 3.141592653589793      # +180 deg
    min_speed_radps: 0.2              # docs/parameters.md
    max_speed_radps: 0.6              # this project's choice
    deadband_radps: 0.03              # this project's choice
    link_radius_m: 0.04               # this project's choice: forearm tube and jaw
    piston: null                      # direct drive: its hall counts are linear in the angle

tool:
  # The V-shaped end-effector tool point (the notch that takes the valve handle and the hot stab's
  # handle), on the forearm axis at this distance beyond DH frame 4. 0: the DH model's d4 already ends at
  # the jaw's notch (this project's reading of the IRSLab model). Keep it on the axis: the 4-DoF inverse
  # kinematics relies on joint 4 not moving the tool point.
  offset_along_axis_m: 0.0

jaw:
  actuation_time_s: 1.5               # this project's choice: open <-> closed travel time
  initially_closed: false
  length_m: 0.10                      # this project's choice: jaw fingers behind the tool point (capsule)

marker:
  # ArUco marker on the jaw grip (the paper used an ARToolkit marker), pose in the end-effector frame:
  # T_ee_marker (the inverse of the paper's ^mM_e). Placed 6 cm behind the tool point on the forearm
  # axis, 3 cm off it, facing the down-looking stereo camera when the forearm points forward
  # (this project's choice of mounting).
  dictionary: DICT_4X4_50
  id: 11
  size_m: 0.04
  position_m: [0.03, 0.0, -0.06]
  rpy_rad: [0.0, 2.34, 0.0]

encoders:
  noise_std_m: 0.000005               # this project's choice: piston-length noise of the hall counts (5 um)
  jaw_rotate_noise_std_rad: 0.0005    # this project's choice
  zero_offset_range_rad: 0.5          # this project's choice: power-up counts are off by U(-r, r)

model_errors:
  # The simulated arm's true DH parameters differ from the table above by these standard deviations,
  # drawn once per arm from the run's generator (stub only). The paper names "the uncertainty in the
  # kinematics model" as a cause of the end-effector error besides the transmission; the values stand for
  # machining and assembly tolerances (this project's choice).
  link_length_std_m: 0.001
  theta_offset_std_rad: 0.003

command_timeout_s: 0.3                # like motion requests (cola2: ~3 periods; docs/parameters.md, "Arm")
stowed_q_rad: [-0.5, 0.2, 1.6, 0.0]   # this project's choice: folded under the bow at power-up
# Pose for the camera calibration of eq. (12): the stereo camera sees the jaw marker clearly and nearly
# face-on, about 0.45 m away, near the image centre (this project's choice; 0, 30, 45, 0 deg).
calibration_q_rad: [0.0, 0.5235987755982988, 0.7853981633974483, 0.0]

resolved_rate:                        # controllers/resolved_rate.py (paper eq. 16)
  gain_per_s: 1.0                     # this project's choice: qdot = gain * J+ x_e
  damping_max: 0.04                   # DLS: largest damping factor lambda (m), used at a singularity
  singular_value_threshold: 0.04      # DLS: damping starts when the smallest singular value is below this
  limit_margin_rad: 0.01              # do not drive a joint closer than this to its limit
  waypoint_tolerance_m: 0.002         # paper: waypoints reached with 2 mm mean error
  jaw_gain_per_s: 1.0                 # this project's choice
  jaw_tolerance_rad: 0.02             # this project's choice
