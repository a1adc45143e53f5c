# An arm request from the executive; the latest of any kind replaces the one before, and like cola2's motion
# requests it expires unless renewed (the vehicle's arm request expiry). One topic carries all three kinds,
# so the vehicle applies them in the order they were sent.
#   kind "velocities": values are joint velocities (rad/s) for the drivers; an empty array stills the arm.
#   kind "tool": values are the tool point's target (x, y, z in the arm base frame, m), driven by the
#                vehicle's resolved-rate control (eq. 16); with has_jaw_angle the jaw rotation is driven to
#                jaw_angle (rad), else held.
#   kind "joints": values are joint targets (rad), a joint-space move.
Header header
string requester
string kind
float64[] values
bool has_jaw_angle
float64 jaw_angle
