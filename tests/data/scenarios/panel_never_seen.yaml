# The front camera is dark from the start: the panel can never be mapped.
name: panel_never_seen
faults:
  - {kind: camera_blackout, at_s: 0.0, params: {camera: front}}
