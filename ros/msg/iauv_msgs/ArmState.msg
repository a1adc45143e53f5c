# The arm as the executive sees it. joint_positions: the best estimate (hall-effect readings plus the
# visual-servo offsets, eq. 14); hall_positions: the relative encoder readings after initialisation (rad).
# zero_id: the id of the last initialisation (std_msgs/UInt32 on iauv/arm/set_zero) applied before this
# state was taken (0: none), so the executive knows when its initialisation has taken effect.
Header header
string[] joint_names
float64[] joint_positions
float64[] hall_positions
bool initialised
bool jaw_closed
bool[] at_limits
uint32 zero_id
