"""A frame: what the monitor shows at one instant of a run, as plain JSON data.

::

    {"t_s": 12.4, "tick": 125, "phase": "Homing", "status": ["RUNNING", "SUCCESS", ...],
     "active": [0, 1, 2, 7], "failures": [{"node": "guard", "index": 9, "reason": "PANEL_LOST", ...}],
     "blackboard": {"attempt": 1}, "view": {"estimate": {...}, "panel": {...}, "truth": {...}},
     "ended": null}

``status`` has one entry per node in pre-order (the order of :func:`iauv.executive.display.describe_nodes`
and of the recorder's ``/iauv/tree``). ``view`` is the top view in the world's NED frame: ``x_m`` north,
``y_m`` east, ``yaw_rad`` from north towards east; the vehicle's estimate and the mapped panel are what the
vehicle knows, the truth is the simulator's and is only drawn, never used. ``ended`` is the run's final
status once it has ended.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any


def pose_2d(position_m: Sequence[float] | None, rpy_rad: Sequence[float] | None) -> dict[str, float] | None:
    """``{"x_m", "y_m", "yaw_rad"}`` of a 3-D position and roll-pitch-yaw, or None."""
    if position_m is None or len(position_m) < 2:
        return None
    yaw = float(rpy_rad[2]) if rpy_rad is not None and len(rpy_rad) >= 3 else 0.0
    return {"x_m": float(position_m[0]), "y_m": float(position_m[1]), "yaw_rad": yaw}


def truth_view(truth: Any) -> dict[str, Any] | None:
    """The vehicle and panel poses of a stub ``truth()`` dictionary (None if it has neither)."""
    if not isinstance(truth, Mapping):
        return None
    out = {}
    for key in ("vehicle", "panel"):
        part = truth.get(key)
        if isinstance(part, Mapping):
            yaw = part.get("yaw_rad")
            rpy = part.get("rpy_rad") or ([0.0, 0.0, yaw] if yaw is not None else None)
            pose = pose_2d(part.get("position_m"), rpy)
            if pose is not None:
                out[key] = pose
    return out or None


def place_failures(failures: Sequence[Mapping[str, Any]], names: Sequence[str],
                   status: Sequence[str]) -> list[dict[str, Any]]:
    """The failures with the index of the node that recorded each: the node of that name that shows
    FAILURE (the last one in pre-order), else the first of that name; None for the runner's and the
    watchdog's own failures."""
    out = []
    for failure in failures:
        name = failure.get("node")
        same = [i for i, n in enumerate(names) if n == name]
        failed = [i for i in same if i < len(status) and status[i] == "FAILURE"]
        index = failed[-1] if failed else (same[0] if same else None)
        out.append({**failure, "index": index})
    return out
