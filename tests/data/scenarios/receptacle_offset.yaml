# After the first intervention the hot stab's receptacle is 3 cm off where its marker says (more than the
# funnel's 2 cm capture radius): every insertion fails with NOT_PLUGGED, the arm backs out still holding
# the stab and the vehicle undocks.
name: receptacle_offset
description: Default start in still water; the receptacle is misplaced from the redocking on.
faults:
  - kind: receptacle_offset
    when: {node_started: Redock}
    params: {offset_m: [0.0, 0.03, 0.0]}
