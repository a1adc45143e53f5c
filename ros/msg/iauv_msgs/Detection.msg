# One detector output: the object's pose in the camera's optical frame (header.frame_id names the camera:
# front, stereo_left), stamped with the image's time.
# kind: panel, valve, connector or jaw_marker.
# pose.covariance: row-major 6 x 6 on [x, y, z, rx, ry, rz] (position, then a small rotation vector about
# the camera axes), all zero when has_covariance is false.
Header header
string kind
geometry_msgs/PoseWithCovariance pose
bool has_covariance
float32 quality
# Detector-specific results (valve_angle_rad, inliers, ...): extra_keys[i] has the value extra_values[i].
string[] extra_keys
float64[] extra_values
