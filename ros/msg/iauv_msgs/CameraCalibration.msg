# The stereo camera's pose in the arm base (^bM_c, eq. 15) the vehicle uses: from its mounting until a
# calibration (eq. 12) succeeds (calibrated true), then the calibrated one. Latched; published at start and
# after each iauv_msgs/CameraCalibrationReq, whose id is echoed in request_id (0: not an answer) with ok
# false and the reason in error when the vehicle refused (no jaw-marker view, arm not initialised).
Header header
uint32 request_id
bool ok
string error
bool calibrated
geometry_msgs/Transform T_base_camera
