description: Small generic subtrees.
subtrees:
  back_off:
    tree:
      sequence:
        - stop_vehicle:
        - wait: {duration_s: 0.2}
  mark:
    parameters:
      key: {type: str}
    tree:
      set_blackboard: {key: $key, value: true}
