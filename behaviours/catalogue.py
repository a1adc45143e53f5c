"""The built-in behaviours and the names mission files call them by.

This is the one place where a built-in behaviour gets its mission-file name (as a BehaviorTree.CPP factory
registers its node types): :func:`register_builtin` hands every pair to a registry by explicit calls.
Importing a behaviour module registers nothing::

    registry = BehaviourRegistry()          # iauv.executive.registry
    register_builtin(registry)
    registry.register("my_step", MyStep)    # a user's own behaviour, next to the built-in ones
"""

from __future__ import annotations

from typing import Any, Protocol

from iauv.behaviours import arm_motion, arm_sensing, common, docking, search
from iauv.behaviours.base import IauvBehaviour


class Registrar(Protocol):
    """Anything behaviours can be registered with (:class:`iauv.executive.registry.BehaviourRegistry`)."""

    def register(self, name: str, cls: type[IauvBehaviour]) -> Any: ...


#: (mission-file name, class) of every built-in behaviour, grouped as the procedure uses them.
BUILTIN: tuple[tuple[str, type[IauvBehaviour]], ...] = (
    # generic steps (behaviours/common.py)
    ("wait", common.Wait),
    ("set_blackboard", common.SetBlackboard),
    ("log", common.Log),
    ("succeed", common.Succeed),
    ("fail", common.Fail),
    ("idle", common.Idle),
    ("stop_vehicle", common.StopVehicle),
    # docking, secs. III-IV (behaviours/docking.py)
    ("map_panel", docking.MapPanel),
    ("go_to_approach_waypoint", docking.GoToApproachWaypoint),
    ("face_panel", docking.FacePanel),
    ("home", docking.Home),
    ("push", docking.Push),
    ("hold_docked", docking.HoldDocked),
    ("undock", docking.Undock),
    ("move_away", docking.MoveAway),
    ("back_away", docking.BackAway),
    # searching for a panel not in view (behaviours/search.py)
    ("turn_by", search.TurnBy),
    ("go_near", search.GoNear),
    ("forget_panel", search.ForgetPanel),
    # intervention, secs. V-VII: the arm's motions (behaviours/arm_motion.py)
    ("initialise_arm", arm_motion.InitialiseArm),
    ("move_joints", arm_motion.MoveJoints),
    ("move_arm_to", arm_motion.MoveArmTo),
    ("move_along_tool", arm_motion.MoveAlongTool),
    ("rotate_jaw", arm_motion.RotateJaw),
    ("set_jaw", arm_motion.SetJaw),
    ("stow_arm", arm_motion.StowArm),
    # ... and what it senses (behaviours/arm_sensing.py)
    ("detect_objects", arm_sensing.DetectObjects),
    ("wait_for_detection", arm_sensing.WaitForDetection),
    ("check_servoing", arm_sensing.CheckServoing),
    ("check_valve_angle", arm_sensing.CheckValveAngle),
    ("calibrate_camera", arm_sensing.CalibrateCamera),
    ("set_detectors", arm_sensing.SetDetectors),
)


def register_builtin(registry: Registrar) -> None:
    """Register every built-in behaviour with ``registry``."""
    for name, cls in BUILTIN:
        registry.register(name, cls)
