# Navigation sensors of the stub Girona 500: rate and Gaussian noise (1 sigma) of each.
# Source: shared reference PARAMETERS.md, "Sensors" table (the Stonefish Girona 500 scenario of
# cola2_stonefish and typical specifications); values marked "this project's choice" are not in it.

dvl:                               # Doppler velocity log: body velocity over the ground
  rate_hz: 5.0                     # PARAMETERS.md: 5 Hz
  velocity_std_mps: 0.003          # PARAMETERS.md: 0.0015 m/s in the scenario, "a few mm/s" as a realistic default

ahrs:                              # attitude and heading reference: roll, pitch, yaw and angular rates
  rate_hz: 20.0                    # PARAMETERS.md: 20 Hz
  roll_pitch_std_rad: 0.0017       # 0.1 deg; this project's choice (a fibre-optic or MEMS AHRS is far better in roll/pitch than in yaw)
  yaw_std_rad: 0.0087              # PARAMETERS.md: about 0.5 deg on yaw
  angular_velocity_std_radps: 0.002  # this project's choice: typical gyro noise at 20 Hz

depth:                             # pressure sensor
  rate_hz: 5.0                     # PARAMETERS.md: 5 Hz
  std_m: 0.01                      # PARAMETERS.md: about 0.01 m

gps:                               # fixes only at the surface
  rate_hz: 1.0                     # PARAMETERS.md: 1 Hz, only at the surface
  std_m: 0.5                       # PARAMETERS.md: 0.5 m
  max_depth_m: 0.5                 # this project's choice: the antenna is out of the water only within ~0.5 m of the surface
