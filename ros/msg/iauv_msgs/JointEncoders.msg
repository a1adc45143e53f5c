# The arm's sensors as its drivers give them: the relative hall-effect encoders (rad, offset by an unknown
# zero until the drivers' initialisation), the jaw's end-of-travel switch, and zero_id, the id of the last
# encoder initialisation the drivers applied (std_msgs/UInt32 on iauv/arm/zero_encoders; 0: none), so a
# reader knows whether a reading was taken after it.
Header header
string[] names
float64[] hall_counts
bool jaw_closed
uint32 zero_id
