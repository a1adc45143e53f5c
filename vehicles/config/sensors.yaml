# Navigation sensors of the stub Girona 500: rate and Gaussian noise (1 sigma) of each.
# Source: docs/parameters.md, "Sensors" (the Stonefish Girona 500 scenario of cola2_stonefish and typical
# specifications); values marked "this project's choice" are not from those sources.

dvl:                               # Doppler velocity log: body velocity over the ground
  rate_hz: 5.0                     # docs/parameters.md: 5 Hz
  velocity_std_mps: 0.003          # docs/parameters.md: 0.0015 m/s in the scenario, "a few mm/s" as a
                                   # realistic default
  bias_std_mps: 0.001              # assumption: a per-run offset of 1 mm/s per axis (the "+-0.1-0.2 cm/s" term of
                                   # 600 kHz DVL long-term accuracy specifications)
  scale_error_std: 0.003           # assumption: 0.3 % per axis (the "+-0.2-0.4 % of speed" term of the same specs;
                                   # a residual misalignment of the DVL head adds to it)
  dropout_rate_hz: 0.0167          # assumption: bottom lock lost about once a minute (bubbles of the thrusters,
                                   # wall and floor multipath in a 5 m tank) ...
  dropout_mean_s: 1.0              # ... for about 1 s (a few pings); readings are missing meanwhile
  latency_s: 0.1                   # assumption: a DVL's velocity is averaged over its ping, so it is about half a
                                   # ping cycle old on arrival: 0.1 s at 5 Hz (docs/parameters.md). The
                                   # vehicle's filter fuses it at its measurement time (estimators/ekf.yaml
                                   # dvl_latency_s, which must equal this; docs/stub.md, "DVL latency")

ahrs:                              # attitude and heading reference: roll, pitch, yaw and angular rates
  rate_hz: 20.0                    # docs/parameters.md: 20 Hz
  roll_pitch_std_rad: 0.0017       # 0.1 deg; this project's choice (a fibre-optic or MEMS AHRS is far better in roll/pitch than in yaw)
  yaw_std_rad: 0.0087              # docs/parameters.md: about 0.5 deg on yaw
  angular_velocity_std_radps: 0.002  # this project's choice: typical gyro noise at 20 Hz
  heading_bias_std_rad: 0.0175     # assumption: 1 deg per run (residual magnetic deviation near steel structures)
  heading_random_walk_rad_per_sqrt_s: 0.00029  # assumption: 1 deg/sqrt(h), the angle random walk of a
                                   # tactical-grade MEMS or low-grade FOG heading unit
  latency_s: 0.0                   # assumption: an AHRS delivers within a few ms, below one physics step

depth:                             # pressure sensor
  rate_hz: 5.0                     # docs/parameters.md: 5 Hz
  std_m: 0.01                      # docs/parameters.md: about 0.01 m
  offset_std_m: 0.02               # assumption: per-run zero offset (surface air pressure, water density; 0.01 %
                                   # full scale of a 200 m sensor)
  latency_s: 0.05                  # assumption: one physics step (filtering in the sensor's electronics)

gps:                               # fixes only at the surface
  rate_hz: 1.0                     # docs/parameters.md: 1 Hz, only at the surface
  std_m: 0.5                       # docs/parameters.md: 0.5 m
  max_depth_m: 0.5                 # this project's choice: the antenna is out of the water only within ~0.5 m of the surface
