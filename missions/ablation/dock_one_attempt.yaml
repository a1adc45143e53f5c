# Ablation of the bundled dock mission (docs/results.md, "Ablation"): missions/dock.yaml with one docking
# attempt instead of three; everything else (the search, the homing guard, face_panel) as bundled.
mission: dock_one_attempt
description: The bundled dock mission with one docking attempt (no retry).
include: [iauv:lib/docking.yaml]
tree:
  name: Docking mission
  call: {subtree: dock, args: {attempts: 1}}
