# One frame of the simulated detection sensor, answering the CameraTrigger whose id is trigger_id: stamped
# with the frame's time, header.frame_id the camera; detections holds those of the kinds asked for that were
# detected (none during a camera blackout).
Header header
uint32 trigger_id
Detection[] detections
