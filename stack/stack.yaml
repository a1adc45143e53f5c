# The vehicle stack (stack/vehicle.py): rates and expiries of the vehicle's own software. SI units.

# The cascade controller's period. Source: cola2 runs its controllers at 10 Hz (PARAMETERS.md).
control_rate_hz: 10.0

# Joint-velocity requests expire like motion requests. Source: cola2's request expiry, three control
# periods at 10 Hz (PARAMETERS.md), so a silent executive leaves the arm still.
arm_request_expiry_s: 0.3

# Visual servo (stack/arm.py, paper eqs. 13-14): a jaw-marker view whose joints differ from the current
# estimate by more than this is an outlier. Source: this project's choice: the transmission errs by about
# 2 deg at most (vehicles/stub/arm.py, after the paper's 1-3 cm at the tool), the kinematic model by less;
# 0.35 rad leaves room for the first view.
servo_max_jump_rad: 0.35

# The arm's control of tool-point (resolved rate, eq. 16) and joint-target requests (stack/arm.py).
# Rate: this project's choice, the behaviours' 10 Hz tick, at which the resolved-rate controller's
# minimum-speed handling was tuned (controllers/resolved_rate.py: a joint's smallest step is its
# minimum speed times this period).
arm_control_rate_hz: 10.0
# Joint-space moves (initialisation's ready pose, stow): qdot = gain * error, clipped to the joints'
# speeds, ending within the tolerance. Source: this project's choice: 1/s brings a joint within the
# tolerance of a 1 rad move in a few seconds at the ECA's 0.3-0.6 rad/s maximum speeds (arm.yaml).
arm_joint_gain_per_s: 1.0
arm_joint_tolerance_rad: 0.01
