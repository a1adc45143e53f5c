# A strong gust (150 N towards the vehicle's back, it faces the panel along north) 4 s into the
# unplugging pushes the vehicle out of the dock: hold_docked fails with PUSHED_OUT, the manipulation is
# halted, the arm retreats and stows, and the vehicle backs out.
name: pushed_out_while_unplugging
description: Default start in still water; a gust pushes the docked vehicle out while it unplugs.
faults:
  - kind: current_gust
    when: {node_started: Unplug connector, after_s: 4.0}
    duration_s: 4.0
    params: {force_ned_n: [-150.0, 0.0, 0.0]}
