# Girona 500 rigid-body and thruster parameters, in the body frame (x forward, y starboard, z down).
# Sources (see docs/parameters.md, "Vehicle dynamics and thrusters"): the UWSim dynamics configuration of
# the Girona 500 (underwater_vehicle_dynamics/config/dynamics_g500.yaml, uji-ros-pkg/underwater_simulation)
# and the Stonefish scenario girona500.scn (cola2_stonefish).

mass_kg: 98.0                       # neutrally buoyant
inertia_kgm2: [8.0, 8.0, 8.0]       # diag(Ixx, Iyy, Izz)
added_mass: [49.0, 49.0, 49.0, 0.0, 0.0, 0.0]           # kg (translation), kg m^2 (rotation)
linear_damping: [0.0, 0.0, 0.0, 130.0, 130.0, 130.0]    # N s/m (translation), N m s (rotation)
quadratic_damping: [148.0, 148.0, 148.0, 180.0, 180.0, 180.0]  # kg/m (translation), kg m^2 (rotation)
                                    # (the rotational entries also damp roll and pitch in the stub's 6-DoF model)

# Restoring moments in roll and pitch (Fossen 2011, sec. 4.1, neutrally buoyant: W = B = mass_kg g).
# Assumption, estimated from the hull geometry of Ribas et al., "Girona 500 AUV: from survey to intervention"
# (IEEE/ASME Trans. Mechatronics, 2012): three hulls in a 1.5 x 1.0 x 1.0 m frame, the two upper ones holding
# the flotation foam and the electronics housing, the lower one the batteries and payload, "centre of gravity
# below the centre of buoyancy" for passive roll/pitch stability. With the three hulls displacing about
# equal volumes and their axes about 0.5 m apart vertically, the centre of buoyancy sits 2/3 of that (0.33 m)
# above the lower hull's axis; with 45 % of the weight in the lower hull the centre of gravity sits at
# 0.55 x 0.5 = 0.28 m: BG about 0.05 m. The UWSim configuration cited above gives the same figure (its
# gravity_center [0, 0, 0.05]: the centre of gravity 5 cm below the body origin, where its buoyancy acts).
# Trimmed level (centre of buoyancy straight above the centre of gravity).
# The stub also lets the translational drag (and the tank jet's force) act at this point: the hulls' frontal
# and side areas are centred at their geometric centre, taken as the centre of buoyancy.
centre_of_buoyancy_m: [0.0, 0.0, -0.05]
gravity_mps2: 9.81

thrusters:                          # thrust = max_thrust_n * u * |u|, u in [-1, 1], first-order lag
  - {name: surge_port,      position_m: [-0.33, -0.26, -0.02], direction: [1.0, 0.0, 0.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: surge_starboard, position_m: [-0.33, 0.26, -0.02],  direction: [1.0, 0.0, 0.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: heave_bow,       position_m: [0.53, 0.0, -0.31],    direction: [0.0, 0.0, 1.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: heave_stern,     position_m: [-0.58, 0.0, -0.31],   direction: [0.0, 0.0, 1.0], max_thrust_n: 140.0, time_constant_s: 0.2}
  - {name: sway,            position_m: [-0.06, 0.03, -0.02],  direction: [0.0, 1.0, 0.0], max_thrust_n: 140.0, time_constant_s: 0.2}
