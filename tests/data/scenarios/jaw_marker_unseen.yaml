# The jaw-marker detector never reports anything: no visual servoing, the arm runs on its hall sensors.
name: jaw_marker_unseen
description: Default start in still water; the jaw marker is never detected.
imperfections: false     # the nominal plant and sensors: with them the hall-only arm misses the valve (seed 1)
faults:
  - kind: detection_dropout
    at_s: 0.0
    params: {detector: jaw_marker}
