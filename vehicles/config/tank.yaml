# The stub's water tank, its current-making thruster, and the contact mechanics with the panel.
# The panel's pose in the tank comes from panel.yaml (world_pose); the vehicle's probes from layout.yaml.

size_m: [16.0, 8.0, 5.0]           # PARAMETERS.md / paper sec. VIII: a 16 x 8 x 5 m tank (x north, y east, z down)
origin_ned_m: [-8.0, -4.0, 0.0]    # this project's choice: the tank's north-west corner at the surface, so the
                                   # world origin is at the tank's centre and the panel (x = 6 m) 2 m from its north wall

physics:
  dt_s: 0.05                       # this project's choice: fixed physics step (20 Hz). The navigation sensors', the
                                   # controller's and the front camera's rates (20, 10, 5 Hz) fall on its steps. Its
                                   # accuracy against a 1 ms step, on 60 s of random thrust steps in the jet
                                   # (tests/test_stub_dynamics.py): 2.1 cm and 0.05 deg of drift, against 1.0 cm and
                                   # 0.05 deg with the 0.02 s step and end-of-step thrust used before (ThrusterBank
                                   # now applies the mid-step thrust). A stub run costs about a third less.
  contact_substeps: 5              # this project's choice: 10 ms steps while in contact (the stiff springs and the
                                   # vehicle's light yaw inertia need them; see contact below)
  contact_margin_m: 0.1            # sub-step while a contact point is this close to the panel face

walls:                             # this project's choice: soft walls so a stray vehicle stays in the tank
  hull_radius_m: 0.75              # half the Girona 500's 1.5 m length
  stiffness_n_per_m: 2000.0
  damping_ns_per_m: 400.0

thruster:                          # the current-making thruster beside the panel (paper sec. VIII)
  enabled: false                   # scenarios switch it on (paper: 6 of the 12 dockings had the current)
  position_in_panel_m: [-1.6, -3.2, 0.0]   # this project's choice: beside the panel, 3.2 m to its left, its jet
  yaw_in_panel_rad: 1.5707963267948966     # blowing along P +y across the homing corridor, 0.9 m in front of a docked vehicle
  max_thrust_n: 137.3              # paper: Seaeye MCT1, 14 kgf maximum thrust
  setpoint_range: [0.3, 0.7]       # paper: re-drawn uniformly in 30-70 % of the maximum thrust ...
  redraw_period_s: 20.0            # paper: ... every 20 s
  time_constant_s: 1.0             # this project's choice: spin-up of a 14 kgf thruster, about 1 s
  nozzle_radius_m: 0.1             # this project's choice: MCT1 duct about 0.2 m across
  half_angle_rad: 0.2              # this project's choice: a turbulent free jet spreads at about 11-12 deg half-angle
  decay_length_m: 3.0              # this project's choice: extra decay (entrainment, losses in a closed tank)
  drag_coefficient: 1.0            # this project's choice: the vehicle absorbs the jet's momentum it intercepts
  vehicle_projected_area_m2: [0.7, 1.2, 1.0]   # this project's choice: Girona 500 (1.5 x 1.0 x 1.0 m open frame) seen along body x, y, z
  max_range_m: 10.0                # this project's choice: no effect beyond 10 m

contact:                           # penalty (spring-damper) contact between vehicle and panel; this project's choice:
  stiffness_n_per_m: 15000.0       # a 35 N push compresses a seat by about 0.8 mm (12 N a probe) ...
  damping_ns_per_m: 1000.0         # seat and face: about 0.6 of critical for the 147 kg vehicle on 3 seats, within what a
                                   # 10 ms step resolves for the 8 kg m^2 yaw inertia (seats 0.55 m off the axis)
  wall_damping_ns_per_m: 50.0      # funnel walls: light; a lateral push at a probe tip moves only ~9 kg (yaw lever)
  friction_coefficient: 0.3        # seat and face friction (wet steel on plastic, roughly); the cone walls are frictionless
  friction_damping_ns_per_m: 100.0 # viscous approximation of that friction below its Coulomb cap
  seat_tolerance_m: 0.005          # a probe is seated with its tip within 5 mm of the seat ...
  radial_tolerance_m: 0.003        # ... and radially inside the throat (up to 3 mm of wall penetration)
  panel_thickness_m: 0.3           # a point further past the face (or the seat) is behind the panel: no contact there
  hull_points_m:                   # bow points that can touch the panel face (body frame): 5 cm clear of it when docked
    - [0.65, -0.30, 0.0]
    - [0.65, 0.30, 0.0]
    - [0.65, 0.0, 0.35]
  face_y_m: [-0.85, 0.85]          # extent of the panel face in P (upper structure with the three funnels);
  face_z_m: [-0.70, 0.60]          # below it the valve and connector panels are recessed 0.28 m (panel.yaml)
