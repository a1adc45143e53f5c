# The arm as the executive sees it. joint_positions: the best estimate (hall-effect readings plus the
# visual-servo offsets, eq. 14); hall_positions: the relative encoder readings after initialisation (rad).
Header header
string[] joint_names
float64[] joint_positions
float64[] hall_positions
bool initialised
bool jaw_closed
bool[] at_limits
