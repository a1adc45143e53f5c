# The mapped panel, from the navigation filter (EKF-SLAM): its pose in the world (NED) and the row-major
# 6 x 6 covariance of [north, east, depth, roll, pitch, yaw]. relative_position_covariance (row-major 3 x 3)
# is the covariance of the panel's position relative to the vehicle's, valid when has_relative is true.
# mapped is false (and the rest meaningless) until the panel has been seen, and again after an unmapping
# request (iauv/navigation/forget_landmark) until it is seen again; forget_id is the id of the last such
# request applied (0 before any).
Header header
bool mapped
cola2_msgs/NED position
float64 roll
float64 pitch
float64 yaw
float64[36] covariance
bool has_relative
float64[9] relative_position_covariance
uint32 forget_id
