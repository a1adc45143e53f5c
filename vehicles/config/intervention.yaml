# The intervention: the stub's contact model of the valve and the hot stab (vehicles/stub/intervention.py)
# and the manipulation behaviours' defaults (behaviours/manipulation.py). Lengths in m, angles in rad.
#
# The paper (Palomeras et al., IROS 2014, secs. V-VII) gives the procedure (pre-manipulation and
# manipulation waypoints for the valve; pre-manipulation, manipulation, unplug and plug for the connector)
# but no distances; the objects' geometry and tolerances are in panel.yaml. Every value here is this
# project's choice, with the reason beside it.

world:
  grasp_offset_m: 0.05          # the point of the hot stab's handle the V-shaped tool takes, this far in
                                #   front of the receptacle's mouth along the stab's axis: the middle of
                                #   the 0.10 m handle the stereo renderer draws (stereo_camera.py)
  grasp_tolerance_m: 0.015      # the closing jaw catches the handle if the tool point is within this of
                                #   the grasp point (the V shape centres a handle that is slightly off)
  seat_tolerance_m: 0.004       # a stab pushed to within this of the receptacle's seat is plugged
  drop_depth_m: 1.0             # a released free stab falls this far (out of the cameras' view)

manipulation:
  ready_q_rad: [0.0, 0.2253, 1.0967, 0.0]   # joints with the tool 12 cm in front of the lower panel's
                                #   face, between the valve and the connector, with the jaw marker in the
                                #   stereo camera's view (inverse kinematics of P (0.16, 0, 0.88) docked)
  pre_manipulation_m: 0.10      # the pre-manipulation waypoint is this far in front of the object along
                                #   its axis: far enough to clear the handle, near enough to keep the jaw
                                #   marker in view
  plug_clearance_m: 0.05        # plugging approaches to this far beyond the unplug distance (the stab
                                #   tip clears the receptacle's mouth)
  pull_margin_m: 0.02           # unplugging pulls this far beyond panel.yaml's unplug_distance_m
  insert_overshoot_m: 0.010     # insertion aims this far past the seat: the stab bottoms out on the way and
                                #   the arm stops there (the plug behaviour takes that as seated)
  retreat_m: 0.10               # a retreat backs the tool this far out along the object's axis
  joint_tolerance_rad: 0.01     # joint-space moves (initialisation, ready, stow) end within this
  joint_gain_per_s: 1.0         # joint-space moves: qdot = gain * error, clipped to the joints' speeds
  init_speed_radps: 0.25        # initialisation drives the joints to their limits at this speed (the
                                #   jaw rotation at its 0.6 rad/s maximum, arm.yaml)
  init_jaw_speed_radps: 0.6
  move_timeout_s: 60.0          # a waypoint not reached by then fails (WAYPOINT_NOT_REACHED)
  grasp_offset_m: 0.05          # where the tool takes the hot stab's handle, in front of the receptacle's mouth
                                #   (as designed: the middle of the handle; world.grasp_offset_m is the truth)
  servo_max_age_s: 5.0          # a jaw-marker detection older than this does not count as servoing
  fresh_s: 1.0                  # detect_objects: a detection at most this old is fresh
  stall_tolerance_m: 0.004      # a waypoint the controller can improve on no further (every joint's next
                                #   minimum-speed step would overshoot) counts as reached within this: at
                                #   10 Hz requests a joint's smallest step moves the tool 3-6 mm
  settle_ticks: 3               # a waypoint counts as reached after this many ticks within tolerance (the
                                #   visual servo's next correction, at the 3 Hz stereo rate, gets a look)
  valve_overturn_rad: 0.1       # the turn asks for this much more than the quarter turn, so it ends against
                                #   the valve's stop (the jaw stalls there) instead of 1-2 deg short of it by
                                #   the jaw angle's estimate and tolerance
  seat_margin_m: 0.008          # plugging: the arm stopping with the tool within the overshoot plus this of
                                #   the insertion aim means the stab bottomed out in its seat (a stab against
                                #   the face stops 8 cm out); covers the few-mm grasp and estimate errors
