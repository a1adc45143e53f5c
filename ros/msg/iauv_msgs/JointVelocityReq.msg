# Joint velocities (rad/s) for the next control period; like cola2's motion requests they expire unless
# renewed. An empty velocities array cancels the requester's previous request.
Header header
string requester
float64[] velocities
