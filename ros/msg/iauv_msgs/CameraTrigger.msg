# Ask the simulated detection sensor for one frame of a camera (camera: front or stereo) searched for the
# kinds listed (as in Detection.kind). id: chosen by the requester, echoed in the DetectionFrame answer.
Header header
uint32 id
string camera
string[] kinds
