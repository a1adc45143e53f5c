# The intervention: the stub's contact model of the valve and the hot stab (vehicles/stub/intervention.py)
# and the arm behaviours' motion tolerances (behaviours/manipulation.py). Lengths in m, angles in rad.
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
  # The arm behaviours' motion tolerances (behaviours/manipulation.py). The procedure's distances, angles
  # and timeouts (pre-manipulation waypoints, grasp point, pull-out, insertion, turn) are parameters of
  # the mission's subtrees, with their reasons: missions/lib/intervention.yaml.
  ready_q_rad: [0.0, 0.2253, 1.0967, 0.0]   # joints with the tool 12 cm in front of the lower panel's
                                #   face, between the valve and the connector, with the jaw marker in the
                                #   stereo camera's view (inverse kinematics of P (0.16, 0, 0.88) docked)
  servo_max_age_s: 5.0          # a jaw-marker detection older than this does not count as servoing
  fresh_s: 1.0                  # an object detection at most this old is fresh
  stall_tolerance_m: 0.004      # a waypoint the controller can improve on no further (every joint's next
                                #   minimum-speed step would overshoot) counts as reached within this: at
                                #   10 Hz requests a joint's smallest step moves the tool 3-6 mm
  settle_ticks: 3               # a waypoint counts as reached after this many ticks within tolerance (the
                                #   visual servo's next correction, at the 3 Hz stereo rate, gets a look)
