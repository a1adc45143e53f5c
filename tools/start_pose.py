"""Where a run starts: the vehicle's true start pose in the panel frame P, and whether the panel is in the
front camera's view from there (the paper's start condition). For campaign statistics and plots only:
they read the simulation's truth, which no decision of a run may do."""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np

from iauv.geometry import inv_T, pose_to_T
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.layout import T_body_front_camera, load_layout, load_panel


def start_in_panel(vehicle: Any) -> dict[str, float | None]:
    """The vehicle's true start pose in the panel frame P (``start_*`` columns), from ``truth()``."""
    truth = getattr(vehicle, "truth", None)
    in_panel = ((truth() if callable(truth) else {}).get("vehicle") or {}).get("in_panel") or {}
    position = in_panel.get("position_m")
    if position is None:
        return {"start_x_m": None, "start_y_m": None, "start_z_m": None, "start_yaw_rad": None}
    return {"start_x_m": float(position[0]), "start_y_m": float(position[1]), "start_z_m": float(position[2]),
            "start_yaw_rad": float(in_panel["yaw_rad"])}



@lru_cache(maxsize=1)
def _front_camera() -> tuple[np.ndarray, Any, np.ndarray]:
    texture = load_panel().texture
    w, h = texture.width_m / 2.0, texture.height_m / 2.0
    corners = np.array([[0.0, -w, -h, 1.0], [0.0, w, -h, 1.0], [0.0, w, h, 1.0], [0.0, -w, h, 1.0]]).T
    return T_body_front_camera(load_layout()), load_camera_config().front.intrinsics(), corners


def panel_in_view(row: Mapping[str, Any]) -> bool | None:
    """Whether the textured panel (its four corners, ``panel.yaml`` ``texture``) is wholly inside the front
    camera's image at the run's true start pose (level, as the vehicle starts): the paper's start condition
    "with the panel in the field of view" (sec. I). None for a row without a start pose."""
    if row.get("start_x_m") is None:
        return None
    T_body_camera, intrinsics, corners = _front_camera()
    T_panel_body = pose_to_T([row["start_x_m"], row["start_y_m"], row["start_z_m"]],
                             [0.0, 0.0, row["start_yaw_rad"]])
    p = (inv_T(T_panel_body @ T_body_camera) @ corners)[:3]
    if np.any(p[2] <= 0):
        return False
    uv = (intrinsics.K @ (p / p[2]))[:2]
    return bool(np.all(uv >= 0) and np.all(uv[0] <= intrinsics.width - 1)
                and np.all(uv[1] <= intrinsics.height - 1))
