# The front camera goes dark one second into homing and stays dark: the guard on the panel detection
# aborts homing (PANEL_LOST). Used with missions/dock.yaml and attempts: 1 to record a failing run
# (tests/data/logs/regenerate.py).
name: homing_blackout
description: Front camera blackout from one second into homing until the end of the run.
faults:
  - kind: camera_blackout
    when: {node_started: Homing, after_s: 1.0}
    params: {camera: front}
