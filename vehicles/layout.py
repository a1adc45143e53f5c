"""The fixed geometry of the scene: the panel and its objects (``config/panel.yaml``) and where things are
mounted on the vehicle (``config/layout.yaml``).

Both files are validated by the pydantic models below; a malformed file raises
:class:`iauv.errors.ConfigError` with file, line and column. Helpers give the transforms everyone needs:

- ``T_world_panel(panel)``: the panel frame P in the world (NED);
- ``docking_pose_in_panel(layout, x_m)``: a vehicle pose in P facing the panel;
- ``T_body_front_camera(layout)``, ``T_body_stereo(layout, side)``: camera optical frames in the body
  (OpenCV optical convention: x right, y down, z forward);
- ``T_body_arm_base(layout)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from iauv.geometry import Array, make_T, pose_to_T, rot_y, rpy_to_R
from iauv.yamlsrc import config_loader

CONFIG_DIR = Path(__file__).parent / "config"

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Positive = Annotated[float, Field(gt=0)]


class Strict(BaseModel):
    """Base of every configuration model: unknown keys are errors, values are not silently coerced."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class WorldPose(Strict):
    position_m: Vec3
    yaw_rad: float = 0.0


class Texture(Strict):
    width_m: Positive
    height_m: Positive


class Funnels(Strict):
    mouth_radius_m: Positive
    throat_radius_m: Positive
    depth_m: Positive
    mouth_x_m: float = 0.0
    centres_yz_m: Annotated[list[Vec2], Field(min_length=1)]


class Valve(Strict):
    position_m: Vec3
    handle_radius_m: Positive
    mark_radius_m: Positive
    mark_hsv: Annotated[list[int], Field(min_length=3, max_length=3)]
    initial_angle_rad: float = 0.0
    turn_angle_rad: float = float(np.pi / 2)
    engage_tolerance_m: Positive = 0.012
    stuck: bool = False


class Connector(Strict):
    position_m: Vec3
    receptacle_mouth_radius_m: Positive = 0.02
    unplug_distance_m: Positive = 0.08
    plugged: bool = True


class Marker(Strict):
    dictionary: str = "DICT_4X4_50"
    id: Annotated[int, Field(ge=0)]
    size_m: Positive
    position_m: Vec3


class PanelConfig(Strict):
    world_pose: WorldPose
    texture: Texture
    funnels: Funnels
    valve: Valve
    connector: Connector
    marker: Marker


class Mount(Strict):
    position_m: Vec3
    rpy_rad: Vec3 = [0.0, 0.0, 0.0]


class StereoMount(Strict):
    position_m: Vec3
    pitch_down_rad: float
    baseline_m: Positive


class ArmBase(Strict):
    position_m: Vec3
    R_body_base: Annotated[list[Vec3], Field(min_length=3, max_length=3)]


class LayoutConfig(Strict):
    probes_tip_m: Annotated[list[Vec3], Field(min_length=1)]
    probe_radius_m: Positive
    docked_x_m: float
    docking_waypoint_x_m: float
    approach_waypoint_x_m: float
    front_camera: Mount
    stereo_camera: StereoMount
    arm_base: ArmBase


load_panel = config_loader(PanelConfig, CONFIG_DIR / "panel.yaml")
load_layout = config_loader(LayoutConfig, CONFIG_DIR / "layout.yaml")


# OpenCV optical frame (x right, y down, z forward) expressed in a forward-looking body-like frame
# (x forward, y right, z down): optical z = body x, optical x = body y, optical y = body z.
R_FORWARD_OPTICAL: Array = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def T_world_panel(panel: PanelConfig) -> Array:
    return pose_to_T(panel.world_pose.position_m, [0.0, 0.0, panel.world_pose.yaw_rad])


def docking_pose_in_panel(x_m: float) -> Array:
    """Pose in P of a vehicle facing the panel on its axis, body origin at ``x_m`` along P x."""
    return make_T(np.eye(3), [x_m, 0.0, 0.0])


def T_body_front_camera(layout: LayoutConfig) -> Array:
    m = layout.front_camera
    return make_T(rpy_to_R(m.rpy_rad) @ R_FORWARD_OPTICAL, m.position_m)


def T_body_stereo(layout: LayoutConfig, side: Literal["left", "right"] = "left") -> Array:
    """Optical frame of one stereo camera: looking forward, pitched down by ``pitch_down_rad``."""
    s = layout.stereo_camera
    # Pitching the forward axis down towards +z is a negative rotation about body y.
    R = rot_y(-s.pitch_down_rad) @ R_FORWARD_OPTICAL
    offset = R[:, 0] * (s.baseline_m if side == "right" else 0.0)  # right camera along optical x
    return make_T(R, np.asarray(s.position_m) + offset)


def T_body_arm_base(layout: LayoutConfig) -> Array:
    return make_T(np.asarray(layout.arm_base.R_body_base, dtype=float), layout.arm_base.position_m)
