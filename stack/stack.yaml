# The vehicle stack (stack/vehicle.py): rates and expiries of the vehicle's own software. SI units.

# The cascade controller's period. Source: cola2 runs its controllers at 10 Hz (docs/parameters.md,
# "Controller").
control_rate_hz: 10.0

# Joint-velocity requests expire like motion requests. Source: cola2's request expiry, three control
# periods at 10 Hz (docs/parameters.md, "Controller"), so a silent executive leaves the arm still.
arm_request_expiry_s: 0.3

# The mechanical limits are detected as on the real arm, from the hall counts alone (stack/arm.py): a
# joint driven by the active request whose counts change by less than limit_stall_tolerance_rad for
# limit_stall_s is against a limit. Source: this project's reasoning: 0.003 rad is six standard deviations
# of the jaw rotation's count noise (arm.yaml, the noisiest) and half of what the slowest driven joint
# (0.06 rad/s, the drivers' minimum) moves in a 0.1 s tick; 0.1 s is one tick at 10 Hz, i.e. two
# readings in a row without motion (initialise_arm then waits for two such ticks before zeroing).
limit_stall_tolerance_rad: 0.003
limit_stall_s: 0.1

# Visual servo (stack/arm.py, paper eqs. 13-14): a jaw-marker view whose joints differ from the current
# estimate by more than this is an outlier. Source: this project's choice: the transmission errs by about
# 2 deg at most (vehicles/stub/arm.py, after the paper's 1-3 cm at the tool), the kinematic model by less;
# 0.35 rad leaves room for the first view.
servo_max_jump_rad: 0.35

# The arm's control of tool-point (resolved rate, eq. 16) and joint-target requests (stack/arm.py).
# Rate: this project's choice, the behaviours' 10 Hz tick, at which the resolved-rate controller's
# minimum-speed handling was tuned (controllers/resolved_rate.py: a joint's smallest step is its
# minimum speed times this period).
arm_control_rate_hz: 10.0
# Joint-space moves (initialisation's ready pose, stow): qdot = gain * error, clipped to the joints'
# speeds, ending within the tolerance. Source: this project's choice: 1/s brings a joint within the
# tolerance of a 1 rad move in a few seconds at the ECA's 0.3-0.6 rad/s maximum speeds (arm.yaml).
arm_joint_gain_per_s: 1.0
arm_joint_tolerance_rad: 0.01
# The docked-state estimate (stack/docking.py): docked once all hold together for hold_s.
docked:
  # A forward wrench request of at least this is active. Source: the paper pushes at 35 N (sec. IV,
  # the push behaviour's default); any deliberate push is well above 20 N, and no other request asks
  # for a forward force.
  min_push_force_n: 20.0
  # The filter's forward speed |u| at most this. Source: this project's reasoning: ten times the DVL's
  # 0.003 m/s noise (sensors.yaml) and filtered, so a seated vehicle passes; a vehicle still entering the
  # funnels under 35 N moves at several cm/s.
  max_forward_speed_mps: 0.03
  # The body origin at most this short of layout.yaml's docked_x_m along the panel's x. Source: this
  # project's reasoning: half the funnels' 0.20 m depth (panel.yaml), so the probe tips are deep inside
  # the cones, where they can only be still while pushing if seated; a probe against the panel face
  # beside a funnel is 0.20 m short. The filter's relative position near the panel errs by cm.
  seat_depth_tolerance_m: 0.10
  # The vehicle's pitch (AHRS) at most this from the mapped panel's. Source: the geometry of the seats: the
  # top probe sits 0.25 m above the lower pair (layout.yaml probes_tip_m), and a probe is on its seat within
  # about 5 mm (the seat at the bottom of the cone, panel.yaml), so 0.005 / 0.25 = 0.02 rad (1.1 deg). The
  # AHRS's pitch is good to 0.1 deg (sensors.yaml).
  max_pitch_error_rad: 0.02
  # How long the three hold together. Source: this project's reasoning: five control periods, two or
  # three DVL readings at 5 Hz confirming the vehicle is still.
  hold_s: 0.5
# The docked navigation mode (stack/navigation.py): while the docked-state estimate above says docked, each
# DVL reading is followed by a position anchor (the vehicle is where it was when the mode began, standard
# deviation anchor_std_m), unless motion_readings in a row have an axis above still_speed_mps: then the DVL
# sees motion (a push-out) and the anchor is dropped until a reading is still again.
docked_navigation:
  # Source: this project's reasoning from the DVL's errors (sensors.yaml): 0.003 m/s white noise and a
  # per-run offset of 0.001 m/s (1 sigma), so a still vehicle reads at most 0.001 * 3 + 0.003 * 4 =
  # 0.015 m/s on an axis (a 3-sigma offset plus 4 sigma of noise: about one reading in 10^4 per axis
  # above it). A vehicle pushed out of the funnels against the 35 N push is driven by tens of newtons on
  # 147 kg (plus added mass) and exceeds it within a fraction of a second (docs/stub.md, "The docked
  # navigation mode").
  still_speed_mps: 0.015
  # Source: this project's reasoning: a still vehicle reads above still_speed_mps about once in 100
  # readings on some axis (measured on the seated stub in the jet, seed 16: 6 of 576, where the seated
  # hull's own rocking adds to the DVL's errors); two in a row about once in 10^4, i.e. every half hour
  # at 5 Hz. A push-out costs the first 0.2 s of its motion (one reading at 5 Hz), centimetres at most,
  # against the 0.10 m the docked-state estimate needs to see it leave.
  motion_readings: 2
  # Source: measured on the stub (docs/stub.md, "The docked navigation mode"): seated and pushing at 35 N in
  # the jet, the hull moves in the seats at 0.7 mm/s (median of the largest axis; 99th percentile 3-4 mm/s,
  # seeds 16 and 58), oscillating about the seat: millimetres. 5 mm covers that play; the anchor's pull
  # against the DVL's 1 mm/s offset then holds the estimate within a few millimetres.
  anchor_std_m: 0.005
