# Ask the vehicle for the camera-to-arm calibration of eq. (12), ^bM_c = ^bM_e (^cM_m ^mM_e)^-1, from the
# jaw-marker views it took since `since` (the arm held still). id: chosen by the requester and echoed in the
# answer (iauv_msgs/CameraCalibration.request_id).
Header header
uint32 id
time since
