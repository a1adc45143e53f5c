# EKF-SLAM navigation filter (Palomeras et al., IROS 2014, sec. III): noises, gate and initial covariances.
# All values SI; angles in rad. Loaded by estimators/config.py (load_ekf_config).

# Which implementation of the same equations runs (estimators/ekf_slam.py):
#   filterpy: filterpy's ExtendedKalmanFilter predict()/update() on the dense F, Q and H (Joseph form):
#             the library the filter is specified on, the reference;
#   kernels:  compiled numba kernels that use the structure of F and H (estimators/ekf_kernels.py),
#             checked against the filterpy path step by step in tests/test_ekf_slam.py.
# Why kernels by default: same results within rounding, several times faster (benchmarks/bench_ekf.py),
# which keeps whole missions and campaigns fast on the stub.
implementation: kernels

# Process noise: the zero-mean white acceleration noise n = [n_u n_v n_w] of the constant-velocity model,
# eq. (2), in the body frame. Source: derived, the paper gives no value: the model must not call the
# accelerations the cascade controller commands outliers, and these reach what the thrusters give (280 N of
# surge or heave on 147 kg with added mass: 1.9 m/s^2, docs/parameters.md and vehicles/config/girona500.yaml),
# so 1 sigma is a third of that, 1.9 m/s^2 at about 3 sigma. With 0.3 m/s^2 a fast heave or surge change got
# its DVL readings gated out until one was forced through; with the DVL's 0.1 s latency that coasting made
# the homing limit-cycle in heave (docs/stub.md, "DVL latency"). With 0.1 m/s^2 the close-range panel
# detections came out at d^2 of 30-170 during the final approach and were gated out for seconds on end.
acceleration_noise_std_mps2: [0.6, 0.6, 0.6]

# AHRS attitude noise [roll, pitch, yaw] (1 sigma). The paper takes the AHRS orientation as a noise-free
# control input; this filter propagates this noise into the prediction (through Rot in eq. 2) and into the
# landmark update (through Rot^T in eqs. 3-4). Source: docs/parameters.md, "Sensors" (AHRS: about 0.5 deg on
# yaw).
# Set all three to 0 for the paper's filter exactly.
ahrs_std_rad: [0.0087, 0.0087, 0.0087]

# Initial vehicle velocity uncertainty (the filter starts at rest). Source: this project's choice: the
# vehicle is at most drifting slowly when navigation starts; the first DVL reading (5 Hz) settles it.
initial_velocity_std_mps: 0.2

# Default noise of a panel detection when the caller gives no R, on the measurement of eqs. (3)-(4):
# landmark position in the body frame [x y z] and landmark orientation in the world [roll pitch yaw],
# camera error only (the AHRS part is added from ahrs_std_rad). Source: this project's choice, after the
# paper's homing precision (sigma 2-4 cm, 0.76 deg, sec. VIII) which a single detection must not beat;
# larger along body x, the camera's depth axis, as for any monocular pose estimate.
landmark_position_std_m: [0.04, 0.02, 0.02]
landmark_rpy_std_rad: [0.017, 0.017, 0.013]

# Floor of the landmark's initial standard deviations when it is mapped from its first detection: the
# propagated covariance (vehicle uncertainty + detection noise) is raised to at least this, so that a
# lucky first detection does not freeze the map. Source: this project's choice (1 cm, 0.5 deg).
landmark_initial_position_std_floor_m: 0.01
landmark_initial_rpy_std_floor_rad: 0.0087

# Mahalanobis gate on every update (DVL, depth, GPS, landmark): a measurement whose innovation has
# d^2 = y^T S^-1 y above the chi-square quantile of this probability (dof = measurement size) is rejected.
# Source: this project's choice; 0.999 rejects 1 in 1000 good measurements and any detection that is
# decimetres off once the panel is mapped.
gate_probability: 0.999

# DVL, depth and GPS readings are applied without the gate after this many rejections in a row of the same
# sensor (never panel detections). Source: this project's choice: 3 readings (0.6 s of DVL at 5 Hz) tell
# a spike from a real change such as the vehicle hitting the panel, which must not lock the filter out.
# When the streak of rejected DVL readings ends in a forced one, the filter takes the rejected readings
# back (re-filtered from before the first; estimators/ekf_slam.py), so the 0.6 s are not dead-reckoned at
# the old speed.
relock_after_rejections: 3

# The panel is mapped again from the current detection after this many panel detections in a row were
# rejected by the gate: the map and the detections keep disagreeing, so the map is wrong (it was made
# during a navigation transient, or the panel moved). The paper's EKF-SLAM keeps updating the landmark
# (sec. III); a gated filter needs this to do so after a large change. Source: this project's choice:
# 15 detections (3 s at the front camera's 5 Hz, cameras.yaml) tell a persistent disagreement from a few outliers
# (the homing's close-up detections, the worst case of the gate, are rejected a few in a row at most).
remap_after_rejections: 15

# Navigation transients. A depth or GPS reading forced through the gate (after relock_after_rejections)
# is the filter's own evidence that its position estimate was wrong by more than its covariance allowed:
# a depth sensor that read a spike and came back, a GPS fix after a long dive. The mapped panel was placed
# by that same estimate plus what the camera saw, so it is moved with the vehicle by the same correction
# (the camera's geometry, the panel relative to the vehicle, is kept; estimators/ekf_slam.py,
# "Navigation transients"). Without this a 5 s depth spike of 1 m at the start of the dock mission left
# the panel mapped 1 m off; the approach then steered the vehicle 1 m below the panel, out of the camera's
# view, and all three attempts ended PANEL_LOST (8 of 40 seeds, 300-339; docs/scenarios.md). After such a
# transient the map is in doubt until a detection agrees with it, and this many rejected detections in a
# row map the panel again (instead of remap_after_rejections), so that a map the shift did not put right
# is replaced while the panel is still in view. Source: this project's choice, the same count as
# relock_after_rejections (3 detections: 0.6 s at the front camera's 5 Hz), since the forced update
# already says something changed.
remap_after_transient_rejections: 3

# The DVL's latency: a reading stamped t (its arrival) measured the body velocity at t - dvl_latency_s, and
# the filter fuses it at that time by re-filtering the calls it received since then (estimators/ekf_slam.py,
# "Delayed DVL readings"). A DVL averages the Doppler shift over its ping, so its velocity refers to the
# middle of the ping cycle, about half a cycle before the reading is sent: 0.1 s at the Girona 500's 5 Hz
# (docs/parameters.md, "Sensors"). It must equal the DVL's actual latency, here the stub's
# (vehicles/config/sensors.yaml dvl.latency_s). 0: no journal.
dvl_latency_s: 0.1

# Covariance hygiene: the fast path keeps P exactly symmetric; every this many steps P is symmetrised (for
# the reference path) and checked by Cholesky, and if the check fails its eigenvalues are floored at
# min_eigenvalue. Source: this project's choice (a 12-state filter in double precision almost never needs
# the repair).
pd_check_interval: 50
min_eigenvalue: 1.0e-12
