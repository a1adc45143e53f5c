# Girona 500 rigid-body and thruster parameters, in the body frame (x forward, y starboard, z down).
# Sources (see shared reference PARAMETERS.md): the UWSim dynamics configuration of the Girona 500
# (underwater_vehicle_dynamics/config/dynamics_g500.yaml, uji-ros-pkg/underwater_simulation) and the
# Stonefish scenario girona500.scn (cola2_stonefish).

mass_kg: 98.0                       # neutrally buoyant
inertia_kgm2: [8.0, 8.0, 8.0]       # diag(Ixx, Iyy, Izz)
added_mass: [49.0, 49.0, 49.0, 0.0, 0.0, 0.0]           # kg (translation), kg m^2 (rotation)
linear_damping: [0.0, 0.0, 0.0, 130.0, 130.0, 130.0]    # N s/m (translation), N m s (rotation)
quadratic_damping: [148.0, 148.0, 148.0, 180.0, 180.0, 180.0]  # kg/m (translation), kg m^2 (rotation)

thrusters:                          # thrust = max_thrust_n * u * |u|, u in [-1, 1], first-order lag
  - {name: surge_port,      position_m: [-0.33, -0.26, -0.02], direction: [1.0, 0.0, 0.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: surge_starboard, position_m: [-0.33, 0.26, -0.02],  direction: [1.0, 0.0, 0.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: heave_bow,       position_m: [0.53, 0.0, -0.31],    direction: [0.0, 0.0, 1.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: heave_stern,     position_m: [-0.58, 0.0, -0.31],   direction: [0.0, 0.0, 1.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: sway,            position_m: [-0.06, 0.03, -0.02],  direction: [0.0, 1.0, 0.0], max_thrust_n: 140.0, time_constant_s: 0.2}
