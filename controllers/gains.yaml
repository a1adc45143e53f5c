# Gains, limits and approach-law parameters of the vehicle controllers (controllers/config.py).
#
# The cascade of Palomeras et al., IROS 2014, Sec. IV and Fig. 3: pose loop (world axes, error -> velocity
# setpoint) -> velocity loop (body axes, velocity error -> force / moment) -> thruster allocation.
# Gains are this project's choice, tuned on the stub's dynamics (vehicles/stub/dynamics.py: 98 kg plus 49 kg
# added mass in translation, 8 kg m^2 in yaw, the damping of vehicles/config/girona500.yaml, 0.2 s thruster
# lag) at the 10 Hz control rate:
# - the velocity loop's integrator already gives zero steady-state position error against a constant force
#   (a current, the tank thruster's jet), so the pose loop is proportional only (a pose integrator on top
#   added 5-20 % overshoot);
# - step responses settle without overshoot in pose (x 2 m ~7 s, z 1 m ~6 s, yaw 1 rad ~4.5 s) and with
#   ~2 % in velocity; a 30 N push moves the vehicle ~10 cm and it is back within 1 cm in ~10 s;
# - kept moderate so that up to 0.3 s of extra delay in the navigation estimate (a 5 Hz DVL) still does not
#   make the loops oscillate (higher velocity-loop gains rejected disturbances faster but limit-cycled then).
# tests/test_controllers_cascade.py checks these step responses. For comparison, the 2012 public Girona 500
# configuration (control_g500; docs/parameters.md, "Controller") used pose z kp 1.2 ki 0.2 kd 5 and yaw
# kp 2.0 ki 0.2 kd 2 on a loop structure of its own, so its numbers do not carry over.

control_period_s: 0.1          # 10 Hz; cola2's request expiry of ~3 periods is 0.3 s (docs/parameters.md,
                               # "Controller")
max_update_interval_s: 0.5     # this project's choice: a longer gap between updates resets every loop
request_expiry_s: 0.3          # expiry behaviours should stamp on their requests: ~3 control periods (cola2)
max_request_age_s: 1.0         # this project's choice: no request outlives 1 s without renewal, whatever its expiry_s
pose_conflict_tolerance: 1.0e-6  # this project's choice: equal-priority poses closer than this (m, rad) agree

twist_reference_time_constant_s: 0.5  # this project's choice: requested twists are shaped by a first-order
                               # reference model whose acceleration is fed forward through the mass, so
                               # the velocity integrator does not wind up on a step (overshoot ~1 %)

pose:                          # pose loop, world axes: kp (1/s), ki (1/s^2), kd (-)
  x: {kp: 0.6, ki: 0.0, kd: 0.0}
  y: {kp: 0.6, ki: 0.0, kd: 0.0}
  z: {kp: 0.6, ki: 0.0, kd: 0.0}
  yaw: {kp: 1.5, ki: 0.0, kd: 0.0}

velocity:                      # velocity loop, body axes: kp (N s/m | N m s), ki (N/m | N m), kd
  u: {kp: 300.0, ki: 100.0, kd: 0.0}
  v: {kp: 300.0, ki: 100.0, kd: 0.0}
  w: {kp: 300.0, ki: 100.0, kd: 0.0}
  r: {kp: 80.0, ki: 200.0, kd: 0.0}

pitch_hold:                    # body pitch -> pitch moment (N m/rad, N m/(rad s), N m s/rad), for a pose requested
                               # on pitch (the push holds the vehicle level: behaviours/docking.py). Designed, not
                               # tuned, on girona500.yaml's pitch plant: 8 kg m^2, 130 N m s of damping and
                               # W BG = 48 N m/rad of righting moment. kp = 3 W BG, so a seat couple of 10-20 N m
                               # (docs/stub.md, "Roll and pitch") pitches the vehicle a quarter as far as with no
                               # hold (48 + 144 against 48 N m/rad) before the integrator takes it up; integral
                               # time kp / ki = 1 s; no kd: the plant's damping is enough (a step moment overshoots
                               # by about a tenth, the integrator's). Crossover about kp / 130 = 1.2 rad/s, well
                               # below the thrusters' 5 rad/s lag and the 10 Hz control rate
                               # (tests/test_controllers_cascade.py).
  pitch: {kp: 144.0, ki: 144.0, kd: 0.0}

max_velocity:                  # docs/parameters.md, "Controller": control_g500's [0.5, 0.2, 0.5, -, -, 0.3]
  u_mps: 0.5
  v_mps: 0.2
  w_mps: 0.5
  r_radps: 0.3

max_wrench:                    # what the thrusters give (docs/parameters.md, "Vehicle dynamics and
                               # thrusters"): 2 x 140 N surge and heave, 1 x 140 N sway,
  x_n: 280.0                   # about 72 N m of yaw moment from the surge pair (140 N x 2 x 0.26 m)
  y_n: 140.0
  z_n: 280.0
  m_nm: 155.0                  # pitch moment of the heave pair, 140 N x (0.53 + 0.58) m (docs/parameters.md):
                               # a requested wrench on pitch, or the pitch hold's
  n_nm: 72.0

approach:                      # eqs. (5)-(6) and the approach waypoint tolerance (the paper, Sec. IV)
  angle_error_rad: 0.3
  approach_factor: 4.0
  max_surge_mps: 0.6
  waypoint_tolerance_m: 0.5
