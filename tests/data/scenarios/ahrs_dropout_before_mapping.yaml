# No AHRS reading for the first 10 s: no prediction and no panel detection can be expressed in the world
# until it is back (stack/navigation.py); the mapping waits and the docking must then succeed.
name: ahrs_dropout_before_mapping
faults:
  - {kind: sensor_dropout, at_s: 0.0, duration_s: 10.0, params: {sensor: ahrs}}
