# How the vehicle's arm control is doing on its current tool or joint request, after each control step.
# requester, kind, target (and jaw_angle when has_jaw_angle) echo the request it is about, so the executive
# can tell a status of its latest target from one of a target it sent before.
#   reached: within the controller's tolerance (tool: the waypoint tolerance and the jaw tolerance with a jaw
#            target; joints: the joint tolerance on every joint).
#   stalled (tool requests): the last control update commanded no position joint.
#   position_error: the estimated tool point's distance to the target (m; 0 for joint requests).
#   jaw_error: the jaw rotation's error (rad; 0 without a jaw target).
Header header
string requester
string kind
float64[] target
bool has_jaw_angle
float64 jaw_angle
bool reached
bool stalled
float64 position_error
float64 jaw_error
