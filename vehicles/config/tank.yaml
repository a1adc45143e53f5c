# The stub's water tank, its current-making thruster, and the contact mechanics with the panel.
# The panel's pose in the tank comes from panel.yaml (world_pose); the vehicle's probes from layout.yaml.

size_m: [16.0, 8.0, 5.0]           # a 16 x 8 x 5 m tank (x north, y east, z down), from the paper's sec. VIII
                                   # (docs/parameters.md, "Panel and tank")
origin_ned_m: [-8.0, -4.0, 0.0]    # this project's choice: the tank's north-west corner at the surface, so the
                                   # world origin is at the tank's centre and the panel (x = 6 m) 2 m from its north wall

physics:
  dt_s: 0.05                       # this project's choice: fixed physics step (20 Hz). The navigation sensors', the
                                   # controller's and the front camera's rates (20, 10, 5 Hz) fall on its steps. Its
                                   # accuracy against a 1 ms step, on 60 s of random thrust steps in the jet
                                   # (tests/test_stub_dynamics.py): 3.1 cm, 0.06 deg in yaw and 0.06 deg in pitch of
                                   # drift with roll and pitch free (2.1 cm and 0.05 deg with them held), against 1.0 cm
                                   # and 0.05 deg with the 0.02 s step and end-of-step thrust used before (ThrusterBank
                                   # now applies the mid-step thrust). A stub run costs about a third less.
  contact_substeps: 5              # this project's choice: 10 ms steps while in contact (the stiff springs and the
                                   # vehicle's light yaw inertia need them; see contact below)
  contact_margin_m: 0.1            # sub-step while a contact point is this close to the panel face
  roll_pitch: true                 # true: roll and pitch as passively stable degrees of freedom (vehicles/stub/dynamics.py,
                                   # restoring moments from girona500.yaml's centre_of_buoyancy_m); false holds them at
                                   # zero (the 4-DoF model, faster). On: held, they change results (the paper's push
                                   # pitches the vehicle 3-5 deg and never seats the top probe; the push that holds the
                                   # vehicle level seats every probe in more runs than the 4-DoF model; docs/stub.md,
                                   # "Roll and pitch")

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
  # The jet: a turbulent round jet whose momentum flux is the thrust (vehicles/stub/current.py, docs/stub.md).
  # Its force on the vehicle is the vehicle's own quadratic damping (girona500.yaml) on the relative water
  # velocity: no separate drag coefficient or area.
  nozzle_radius_m: 0.1             # assumption: the MCT1's duct is about 0.2 m across
  spreading_rate: 0.094            # Pope, Turbulent Flows (2000), sec. 5.1 (Hussein et al. 1994): dr_1/2/ds of a
                                   # round jet
  turbulence_intensity: [0.25, 0.20]  # Pope fig. 5.8 / Hussein et al. 1994: rms axial and lateral fluctuation
                                   # over the mean velocity on the jet's axis
  hull_half_length_m: 0.5          # the jet is averaged over bow, centre and stern 0.5 m apart (Girona 500: 1.5 m long)
  max_range_m: 7.2                 # the jet meets the tank's far wall 7.2 m from the thruster (tank 8 m wide)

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
