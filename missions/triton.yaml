# The full TRITON intervention (Palomeras et al., IROS 2014, sec. VIII and Fig. 8) as one mission: dock
# into the panel, initialise the arm, turn the valve and unplug the hot stab, undock, move away to a
# random position (drawn from the run's generator: in the paper the vehicle was moved by hand), dock again
# with the same subtree, plug the hot stab back, undock. The paper's run took 481 s: docked at 99 s, valve
# and connector done by 325 s, the second docking from 343 s took 90 s, undocked at 481 s.
#
# Failures: a stuck valve (VALVE_STUCK), a stab that does not go in (NOT_PLUGGED, after plug_attempts
# tries), the jaw marker never seen with require_servoing (NO_SERVOING), or the vehicle pushed out of the
# dock (PUSHED_OUT) end the mission after the arm has retreated and the vehicle has backed out
# (missions/lib/intervention.yaml).
mission: triton
description: Dock, turn the valve, unplug the hot stab, undock, move away, redock, plug it back, undock.
parameters:
  attempts: {type: int, default: 3, description: docking attempts per docking}
  require_servoing: {type: bool, default: false, description: "fail (NO_SERVOING) if the jaw marker is never seen, instead of going on with the hall sensors"}
  plug_attempts: {type: int, default: 2, description: insertion attempts when plugging}
include: [lib/docking.yaml, lib/intervention.yaml]
tree:
  name: TRITON intervention
  sequence:
    - phase: Docking
      call: {subtree: dock, args: {attempts: $attempts}}
    - phase: Valve turning and unplugging
      call: {subtree: turn_and_unplug, args: {require_servoing: $require_servoing}}
    - phase: Undocking
      undock: {distance_m: 1.0}
    - phase: Moving away
      move_away: {random: true}
    - phase: Redocking
      name: Redock
      call: {subtree: dock, args: {attempts: $attempts}}
    - phase: Plugging
      call: {subtree: plug_back, args: {require_servoing: $require_servoing, plug_attempts: $plug_attempts}}
    - phase: Final undocking
      undock: {distance_m: 1.0}
