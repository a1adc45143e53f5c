# The jaw-marker detector never reports anything: no visual servoing, the arm runs on its hall sensors.
name: jaw_marker_unseen
description: Default start in still water; the jaw marker is never detected.
faults:
  - kind: detection_dropout
    at_s: 0.0
    params: {detector: jaw_marker}
