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
