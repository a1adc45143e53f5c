# How the stub's plant differs from the nominal vehicle of girona500.yaml. The controllers (thruster
# allocation, feed-forward) keep the nominal parameters; the stub's dynamics and thrusters use these.
# All values are stated assumptions (docs/stub.md, "Imperfections"); a scenario with `imperfections: false`
# runs the nominal plant. Every draw comes from the run's generator (StubWorld spawns a stream for it).

thrusters:                         # the five Seaeye MCT1-class thrusters (14.3 kgf each; docs/parameters.md)
  deadband: 0.05                   # assumption: below 5 % setpoint the motor controller does not turn the propeller
  reverse_ratio: 0.8               # assumption: reverse thrust 80 % of forward at the same setpoint (a propeller
                                   # pitched for forward thrust; Blue Robotics' public T200 curves show 4.1 vs 5.1 kgf)
  gain_std: 0.05                   # assumption: 5 % unit-to-unit spread of the thrust gain (wear, manufacturing)

spread:                            # per-run factor (1 + std N(0, 1)) on each nominal parameter
  mass_std: 0.02                   # assumption: payload and trim ballast differ a few kg between dives
  inertia_std: 0.10                # assumption: the inertia of an open frame is estimated, not measured
  added_mass_std: 0.20             # assumption: added mass from strip theory / CFD is good to about 20 %
  linear_damping_std: 0.20         # assumption: damping identified in a tank is good to about 20 %
  quadratic_damping_std: 0.20
  min_factor: 0.5                  # a factor is clipped to [0.5, 1.5]
