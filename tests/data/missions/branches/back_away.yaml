# Back away 1.5 m (at most 15 s), as the dock mission's search does to widen the camera's view.
mission: back_away
description: Back away from where the vehicle starts.
tree:
  back_away: {distance_m: 1.5, timeout_s: 15.0}
