bool x
bool y
bool z
bool roll
bool pitch
bool yaw
