"""The Foxglove channels of a run: what the 3D, Image, Plot, State Transitions and Log panels show.

A recorded (or live) run carries, beside the channels replay needs (``tools/recorder.py``), channels in
Foxglove's well-known schemas, built and encoded (protobuf) with the ``foxglove-sdk`` package, and JSON
channels with real JSON Schemas (``tools/log_schemas.py``):

=============================== ==================== ===================================================
topic                           schema               when
=============================== ==================== ===================================================
``/tf``                         FrameTransforms      the estimate's frames every ``transform_period_s``;
                                                     the truth's, the arm's and the fixed mounts at every
                                                     truth sample (1 s)
``/scene``                      SceneUpdate          once: the panel, funnels, valve, connector, marker
                                                     (frame ``panel_truth``), the probes and the vehicle
                                                     (frame ``body``)
``/nav/pose_estimate``          PoseInFrame          with the estimate's frames
``/nav/pose_truth``             PoseInFrame          at every truth sample
``/nav/odometry``               Odometry             at every truth sample: the estimate with its position
                                                     and velocity covariances
``/camera/<name>/image``        CompressedImage      JPEG, at most every ``image_period_s`` (images
                                                     perception only)
``/camera/<name>/calibration``  CameraCalibration    with each image
``/camera/<name>/annotations``  ImageAnnotations     with each image: the detections in it
``/log``                        Log                  phase changes, failures with reasons, vehicle events,
                                                     faults injected, the end of the run
``/iauv/tree_state``            JSON                 every segment: every node's status, by node key
``/iauv/homing_error``          JSON                 the vehicle's pose error to the docked pose, in the
                                                     panel frame: estimate and truth
=============================== ==================== ===================================================

The frames form one tree rooted at ``world`` (NED)::

    world ─┬─ body ─┬─ front, stereo_left, stereo_right        (camera optical frames)
           │        └─ arm_base ─ arm_link1 ─ ... ─ arm_link4 ─ end_effector
           ├─ body_truth
           ├─ panel                (the mapped panel, once the filter has it)
           ├─ panel_truth
           └─ view                 (world turned z-up, the 3D panel's display frame)

:class:`FoxgloveChannels` is a listener of the :class:`tools.recorder.Recorder`: after each segment it
gets the segment's message, the reads of the segment and the truth when it was sampled, and writes to one
or more channel sinks (the MCAP log, the live server of ``tools/live.py``). It reads what the tree read
(the recording proxy's last values), the truth the recorder sampled and, for images and their
detections, the vehicle's :class:`vehicles.hal.CameraFeed` and ``perception.latest`` (queries without
side effects): it never calls into the vehicle in a way that would change the run.

What is simplified: the arm's frames come from the joints the vehicle estimates (the tree's last
``arm.state()`` read, else the truth's report of that estimate), so they move at the truth's rate when the
tree is not reading the arm; the vehicle is drawn as the box around its thrusters, cameras and arm base
with the thrusters as cylinders (the configuration gives no hull); the valve and connector are drawn where
the panel configuration puts them (the valve's turn and an unplugged connector are not animated); the
orientation block of the odometry covariance is zero ("unknown" in the schema): the filter takes the
attitude from the AHRS without a covariance of its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import cv2
import numpy as np
import orjson
from foxglove import messages as fm
from foxglove.messages import Timestamp

from iauv.geometry import Array, inv_T, make_T, rot_x, rot_y, rotation_rows
from iauv.tools.log_schemas import STATUSES, node_keys, tree_state_schema
from iauv.vehicles.arm_kinematics import ArmKinematics, load_arm_config
from iauv.vehicles.cameras import CameraIntrinsics, load_camera_config
from iauv.vehicles.hal import CameraFeed, CameraImage, DetectionKind
from iauv.vehicles.layout import (
    LayoutConfig,
    PanelConfig,
    T_body_arm_base,
    T_body_front_camera,
    T_body_stereo,
    load_layout,
    load_panel,
)
from iauv.vehicles.params import VehicleParams, load_vehicle_params

TOPIC_TF = "/tf"
TOPIC_SCENE = "/scene"
TOPIC_POSE_ESTIMATE = "/nav/pose_estimate"
TOPIC_POSE_TRUTH = "/nav/pose_truth"
TOPIC_ODOMETRY = "/nav/odometry"
TOPIC_LOG = "/log"
TOPIC_TREE_STATE = "/iauv/tree_state"
TOPIC_HOMING_ERROR = "/iauv/homing_error"
CAMERAS = ("front", "stereo_left")

WORLD, BODY, BODY_TRUTH, PANEL, PANEL_TRUTH, VIEW = (
    "world",
    "body",
    "body_truth",
    "panel",
    "panel_truth",
    "view",
)
ARM_BASE, END_EFFECTOR = "arm_base", "end_effector"
ARM_LINKS = tuple(f"arm_link{i}" for i in range(1, 5))

_DETECTIONS_BY_CAMERA = {
    "front": (DetectionKind.PANEL,),
    "stereo_left": (DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER),
}

HOMING_ERROR_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "iauv.homing_error",
    "type": "object",
    "description": "The vehicle's pose in the panel frame P minus the docked pose (layout.yaml docked_x_m): "
    "x into the panel, y right, z down (m), yaw (rad). 'estimate' from the filter's vehicle "
    "and mapped panel, 'truth' from the simulator; each only when available.",
    "properties": {
        "t_s": {"type": "number"},
        "estimate": {
            "type": "object",
            "properties": {
                "x_m": {"type": "number"},
                "y_m": {"type": "number"},
                "z_m": {"type": "number"},
                "yaw_rad": {"type": "number"},
            },
        },
        "truth": {
            "type": "object",
            "properties": {
                "x_m": {"type": "number"},
                "y_m": {"type": "number"},
                "z_m": {"type": "number"},
                "yaw_rad": {"type": "number"},
            },
        },
    },
    "required": ["t_s"],
}


class ChannelSink(Protocol):
    """Where channel messages go: the MCAP log (``McapSink``) or the live server (``LiveServer``)."""

    def add_channel(
        self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes, message_encoding: str
    ) -> None: ...

    def write(self, topic: str, t_s: float, message: bytes) -> None: ...


@dataclass(frozen=True)
class FoxgloveOptions:
    """Rates of the Foxglove channels. ``image_period_s`` None: no images."""

    transform_period_s: float = 0.5  # the estimate's frames (2 Hz; the tree ticks at 10 Hz)
    image_period_s: float | None = 0.5  # 2 Hz of the cameras' 5 Hz (front) and 3 Hz (stereo)
    jpeg_quality: int = 75  # OpenCV's JPEG quality, 0-100


# ---------------------------------------------------------------------------------------------------------
# Message builders (plain functions of plain values)


def stamp(t_s: float) -> Timestamp:
    t_ns = int(round(t_s * 1e9)) if t_s > 0.0 else 0
    return Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def quaternion_from_R(R: Array) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation matrix (Shepperd's method: the largest of the four divisors)."""
    m00, m01, m02 = float(R[0][0]), float(R[0][1]), float(R[0][2])
    m10, m11, m12 = float(R[1][0]), float(R[1][1]), float(R[1][2])
    m20, m21, m22 = float(R[2][0]), float(R[2][1]), float(R[2][2])
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        return (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s
    if m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        return 0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s
    if m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        return (m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s
    s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
    return (m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (the project's ZYX convention)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def _xyz(v: Sequence[float]) -> Sequence[float]:
    """The first three numbers of a vector (a numpy array's as Python floats, in one call; the messages'
    fields take ints and floats alike)."""
    return v.tolist() if type(v) is np.ndarray else v  # type: ignore[attr-defined, return-value]


def vector3(v: Sequence[float]) -> fm.Vector3:
    x, y, z = _xyz(v)[:3]
    return fm.Vector3(x=x, y=y, z=z)


def pose(position: Sequence[float], q: Sequence[float]) -> fm.Pose:
    x, y, z = _xyz(position)[:3]
    qx, qy, qz, qw = q
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=fm.Quaternion(x=qx, y=qy, z=qz, w=qw))


def pose_of_T(T: Array) -> fm.Pose:
    return pose(T[:3, 3], quaternion_from_R(T))


def frame_transform(
    ts: Timestamp, parent: str, child: str, position: Sequence[float], q: Sequence[float]
) -> fm.FrameTransform:
    x, y, z = _xyz(position)[:3]
    qx, qy, qz, qw = q
    return fm.FrameTransform(
        timestamp=ts,
        parent_frame_id=parent,
        child_frame_id=child,
        translation=fm.Vector3(x=x, y=y, z=z),
        rotation=fm.Quaternion(x=qx, y=qy, z=qz, w=qw),
    )


def transform_of_T(ts: Timestamp, parent: str, child: str, T: Array) -> fm.FrameTransform:
    return frame_transform(ts, parent, child, T[:3, 3], quaternion_from_R(T))


def _color(r: float, g: float, b: float, a: float = 1.0) -> fm.Color:
    return fm.Color(r=r, g=g, b=b, a=a)


_R_X_TO_Z = rot_y(math.pi / 2)  # a cylinder's axis (its z) along the frame's x


def panel_entities(panel: PanelConfig, ts: Timestamp, frame: str = PANEL_TRUTH) -> list[fm.SceneEntity]:
    """The panel in its frame P (x into the panel, y right, z down): the textured face, the funnels
    (truncated cones opening towards -x, mouth to seat), the valve, the hot-stab connector and the marker."""
    tex, f = panel.texture, panel.funnels
    face = fm.CubePrimitive(
        pose=pose([0.01, 0.0, 0.0], (0.0, 0.0, 0.0, 1.0)),
        size=fm.Vector3(x=0.02, y=tex.width_m, z=tex.height_m),
        color=_color(0.55, 0.55, 0.5),
    )
    q_axis_x = quaternion_from_R(_R_X_TO_Z)
    funnels = [
        fm.CylinderPrimitive(
            pose=pose([f.mouth_x_m + 0.5 * f.depth_m, y, z], q_axis_x),
            size=fm.Vector3(x=2 * f.mouth_radius_m, y=2 * f.mouth_radius_m, z=f.depth_m),
            bottom_scale=1.0,
            top_scale=f.throat_radius_m / f.mouth_radius_m,
            color=_color(0.95, 0.75, 0.1, 0.8),
        )
        for y, z in f.centres_yz_m
    ]
    v = panel.valve
    valve = [
        fm.CylinderPrimitive(
            pose=pose(v.position_m, q_axis_x),
            size=fm.Vector3(x=2 * v.handle_radius_m, y=2 * v.handle_radius_m, z=0.02),
            bottom_scale=1.0,
            top_scale=1.0,
            color=_color(0.3, 0.3, 0.3),
        )
    ]
    marks = []
    for k in range(3):  # painted ends at 0, 90 and 180 deg about the valve's axis
        a = v.initial_angle_rad + k * math.pi / 2
        p = [
            v.position_m[0] - 0.01,
            v.position_m[1] + v.handle_radius_m * math.cos(a),
            v.position_m[2] - v.handle_radius_m * math.sin(a),
        ]
        d = 2 * v.mark_radius_m
        marks.append(
            fm.SpherePrimitive(
                pose=pose(p, (0.0, 0.0, 0.0, 1.0)),
                size=fm.Vector3(x=d, y=d, z=d),
                color=_color(1.0, 0.3, 0.05),
            )
        )
    c = panel.connector
    connector = fm.CylinderPrimitive(
        pose=pose([c.position_m[0] - 0.04, c.position_m[1], c.position_m[2]], q_axis_x),
        size=fm.Vector3(x=2 * c.receptacle_mouth_radius_m, y=2 * c.receptacle_mouth_radius_m, z=0.08),
        bottom_scale=1.0,
        top_scale=1.0,
        color=_color(0.1, 0.4, 0.9),
    )
    m = panel.marker
    marker = fm.CubePrimitive(
        pose=pose([m.position_m[0] - 0.002, m.position_m[1], m.position_m[2]], (0.0, 0.0, 0.0, 1.0)),
        size=fm.Vector3(x=0.004, y=m.size_m, z=m.size_m),
        color=_color(0.05, 0.05, 0.05),
    )
    label = fm.TextPrimitive(
        pose=pose([0.0, 0.0, -0.5 * tex.height_m - 0.45], (0.0, 0.0, 0.0, 1.0)),
        billboard=True,
        font_size=14.0,
        scale_invariant=True,
        color=_color(1.0, 1.0, 1.0),
        text="panel",
    )
    return [
        fm.SceneEntity(timestamp=ts, frame_id=frame, id="panel", cubes=[face], texts=[label]),
        fm.SceneEntity(timestamp=ts, frame_id=frame, id="funnels", cylinders=funnels),
        fm.SceneEntity(timestamp=ts, frame_id=frame, id="valve", cylinders=valve, spheres=marks),
        fm.SceneEntity(timestamp=ts, frame_id=frame, id="connector", cylinders=[connector], cubes=[marker]),
    ]


PROBE_LENGTH_M = 0.30  # display only: the probes are drawn as rods this long behind their tips


def vehicle_entities(
    layout: LayoutConfig, params: VehicleParams, ts: Timestamp, frame: str = BODY
) -> list[fm.SceneEntity]:
    """The vehicle in the body frame: the probes (rods ending at their tips, with their radius) and a shape,
    the box around the thrusters, cameras and arm base with each thruster as a cylinder along its thrust."""
    q_axis_x = quaternion_from_R(_R_X_TO_Z)
    d = 2 * layout.probe_radius_m
    probes = [
        fm.CylinderPrimitive(
            pose=pose([tip[0] - 0.5 * PROBE_LENGTH_M, tip[1], tip[2]], q_axis_x),
            size=fm.Vector3(x=d, y=d, z=PROBE_LENGTH_M),
            bottom_scale=1.0,
            top_scale=1.0,
            color=_color(0.85, 0.85, 0.9),
        )
        for tip in layout.probes_tip_m
    ]
    mounts = [t.position_m for t in params.thrusters]
    mounts += [layout.front_camera.position_m, layout.stereo_camera.position_m, layout.arm_base.position_m]
    pts = np.asarray(mounts, dtype=float)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    hull = fm.CubePrimitive(
        pose=pose(0.5 * (lo + hi), (0.0, 0.0, 0.0, 1.0)),
        size=fm.Vector3(x=float(hi[0] - lo[0]), y=float(hi[1] - lo[1]), z=float(hi[2] - lo[2])),
        color=_color(0.95, 0.85, 0.2, 0.35),
    )
    thrusters = []
    for t in params.thrusters:
        axis = np.asarray(t.direction, dtype=float)
        axis = axis / np.linalg.norm(axis)
        # A rotation taking z to the thrust direction (about z x axis).
        z = np.array([0.0, 0.0, 1.0])
        v = np.cross(z, axis)
        s, c = float(np.linalg.norm(v)), float(z @ axis)
        if s < 1e-9:
            R = np.eye(3) if c > 0 else rot_x(math.pi)
        else:
            k = v / s
            K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
            R = np.eye(3) + s * K + (1 - c) * (K @ K)
        thrusters.append(
            fm.CylinderPrimitive(
                pose=pose(t.position_m, quaternion_from_R(R)),
                size=fm.Vector3(x=0.1, y=0.1, z=0.15),
                bottom_scale=1.0,
                top_scale=1.0,
                color=_color(0.2, 0.2, 0.2),
            )
        )
    return [
        fm.SceneEntity(timestamp=ts, frame_id=frame, id="probes", cylinders=probes),
        fm.SceneEntity(timestamp=ts, frame_id=frame, id="vehicle", cubes=[hull], cylinders=thrusters),
    ]


def scene_update(panel: PanelConfig, layout: LayoutConfig, params: VehicleParams, t_s: float) -> bytes:
    ts = stamp(t_s)
    return fm.SceneUpdate(
        entities=[*panel_entities(panel, ts), *vehicle_entities(layout, params, ts)]
    ).encode()


def calibration(camera: str, intr: CameraIntrinsics, ts: Timestamp) -> bytes:
    K = [float(v) for v in np.asarray(intr.K).reshape(-1)]
    P = [K[0], K[1], K[2], 0.0, K[3], K[4], K[5], 0.0, K[6], K[7], K[8], 0.0]
    return fm.CameraCalibration(
        timestamp=ts,
        frame_id=camera,
        width=intr.width,
        height=intr.height,
        distortion_model="plumb_bob",
        D=[0.0] * 5,
        K=K,
        R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P=P,
    ).encode()


def project(
    intr: CameraIntrinsics, T_camera_object: Array, points_m: Array
) -> list[tuple[float, float]] | None:
    """Pixels of points given in the object's frame; None when one is behind the camera."""
    p = points_m @ np.asarray(T_camera_object)[:3, :3].T + np.asarray(T_camera_object)[:3, 3]
    if np.any(p[:, 2] <= 1e-6):
        return None
    uv = p @ np.asarray(intr.K).T
    return [(float(u / w), float(v / w)) for u, v, w in uv]


def _text(ts: Timestamp, uv: tuple[float, float], text: str, color: fm.Color) -> fm.TextAnnotation:
    return fm.TextAnnotation(
        timestamp=ts,
        position=fm.Point2(x=uv[0], y=uv[1] - 8.0),
        text=text,
        font_size=14.0,
        text_color=color,
        background_color=_color(0.0, 0.0, 0.0, 0.5),
    )


def detection_annotations(
    detections: Iterable[Any],
    intr: CameraIntrinsics,
    panel: PanelConfig,
    jaw_marker_size_m: float,
    ts: Timestamp,
) -> bytes:
    """The detections made in one image, drawn on it: the panel's texture outline, the valve's handle
    circle, the markers' squares, each with its kind and quality."""
    points, circles, texts = [], [], []
    for det in detections:
        kind = det.kind
        color = {
            DetectionKind.PANEL: _color(0.1, 1.0, 0.2),
            DetectionKind.VALVE: _color(1.0, 0.5, 0.0),
            DetectionKind.CONNECTOR: _color(0.2, 0.6, 1.0),
        }.get(kind, _color(1.0, 0.2, 1.0))
        label = f"{kind.value} q={float(det.quality):.2f}"
        if kind == DetectionKind.VALVE:
            uv = project(intr, det.T_camera_object, np.zeros((1, 3)))
            if uv is None:
                continue
            z = float(np.asarray(det.T_camera_object)[2, 3])
            r_px = intr.fx * panel.valve.handle_radius_m / z
            circles.append(
                fm.CircleAnnotation(
                    timestamp=ts,
                    position=fm.Point2(x=uv[0][0], y=uv[0][1]),
                    diameter=2 * r_px,
                    thickness=2.0,
                    outline_color=color,
                    fill_color=_color(0.0, 0.0, 0.0, 0.0),
                )
            )
            texts.append(_text(ts, (uv[0][0] - r_px, uv[0][1] - r_px), label, color))
            continue
        if kind == DetectionKind.PANEL:
            w, h = 0.5 * panel.texture.width_m, 0.5 * panel.texture.height_m
            corners = np.array([[0.0, -w, -h], [0.0, w, -h], [0.0, w, h], [0.0, -w, h]])
        else:
            s = 0.5 * (panel.marker.size_m if kind == DetectionKind.CONNECTOR else jaw_marker_size_m)
            corners = np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
        uv = project(intr, det.T_camera_object, corners)
        if uv is None:
            continue
        points.append(
            fm.PointsAnnotation(
                timestamp=ts,
                type=fm.PointsAnnotationType.LineLoop,
                points=[fm.Point2(x=u, y=v) for u, v in uv],
                outline_color=color,
                thickness=2.0,
            )
        )
        texts.append(_text(ts, min(uv, key=lambda p: p[1]), label, color))
    return fm.ImageAnnotations(circles=circles, points=points, texts=texts).encode()


def log_message(t_s: float, level: fm.LogLevel, name: str, message: str) -> bytes:
    return fm.Log(timestamp=stamp(t_s), level=level, name=name, message=message).encode()


def homing_error(
    panel_position_m: Sequence[float],
    panel_rpy_rad: Sequence[float],
    position_m: Sequence[float],
    yaw_rad: float,
    docked_x_m: float,
) -> dict[str, float]:
    """The vehicle's position in the panel frame P minus the docked pose ``(docked_x_m, 0, 0)``, and its yaw
    minus the panel's (on Python floats: this runs several times a second)."""
    R = rotation_rows(float(panel_rpy_rad[0]), float(panel_rpy_rad[1]), float(panel_rpy_rad[2]))
    d = [float(position_m[i]) - float(panel_position_m[i]) for i in range(3)]
    x, y, z = (R[0][i] * d[0] + R[1][i] * d[1] + R[2][i] * d[2] for i in range(3))  # R^T d
    dyaw = (float(yaw_rad) - float(panel_rpy_rad[2]) + math.pi) % (2 * math.pi) - math.pi
    return {"x_m": x - docked_x_m, "y_m": y, "z_m": z, "yaw_rad": dyaw}


def _six_by_six(top_left: Any) -> list[float]:
    """A 3 x 3 covariance as the top-left block of a row-major 6 x 6 one, zero elsewhere (the schemas'
    "unknown")."""
    rows = np.asarray(top_left, dtype=float).tolist()
    out = [0.0] * 36
    for i in range(3):
        out[6 * i : 6 * i + 3] = rows[i]
    return out


# ---------------------------------------------------------------------------------------------------------
# The channels of a run


_WELL_KNOWN = {
    TOPIC_TF: fm.FrameTransforms,
    TOPIC_SCENE: fm.SceneUpdate,
    TOPIC_POSE_ESTIMATE: fm.PoseInFrame,
    TOPIC_POSE_TRUTH: fm.PoseInFrame,
    TOPIC_ODOMETRY: fm.Odometry,
    TOPIC_LOG: fm.Log,
    **{f"/camera/{c}/image": fm.CompressedImage for c in CAMERAS},
    **{f"/camera/{c}/calibration": fm.CameraCalibration for c in CAMERAS},
    **{f"/camera/{c}/annotations": fm.ImageAnnotations for c in CAMERAS},
}
_LEVEL = {
    "SUCCESS": fm.LogLevel.Info,
    "RUNNING": fm.LogLevel.Info,
    "FAILURE": fm.LogLevel.Error,
    "HALTED": fm.LogLevel.Warning,
}
_STATUS_BYTES = {s: orjson.dumps(s) for s in STATUSES}


def channel_schemas(tree: Sequence[Mapping[str, Any]]) -> list[tuple[str, str, str, bytes, str]]:
    """``(topic, schema name, schema encoding, schema data, message encoding)`` of every Foxglove channel."""
    out = []
    for topic, cls in _WELL_KNOWN.items():
        schema = cls.get_schema()
        out.append((topic, schema.name, schema.encoding, bytes(schema.data), "protobuf"))
    out.append(
        (TOPIC_TREE_STATE, "iauv.tree_state", "jsonschema", orjson.dumps(tree_state_schema(tree)), "json")
    )
    out.append(
        (TOPIC_HOMING_ERROR, "iauv.homing_error", "jsonschema", orjson.dumps(HOMING_ERROR_SCHEMA), "json")
    )
    return out


class FoxgloveChannels:
    """Writes the Foxglove channels of a run to ``sinks``; called by the recorder after every segment as
    ``channels(message, segment, truth)`` (see the module docstring)."""

    def __init__(
        self,
        tree: Sequence[Mapping[str, Any]],
        vehicle: Any,
        sinks: Sequence[ChannelSink],
        options: FoxgloveOptions | None = None,
        *,
        phases: Callable[[], Sequence[Any]] | None = None,
        perception: str | None = None,
    ) -> None:
        self.options = options or FoxgloveOptions()
        self.vehicle = vehicle  # the recording proxy: ``seen`` holds the tree's reads
        inner = getattr(vehicle, "inner", vehicle)
        self._inner = inner
        self.sinks = list(sinks)
        self.tree = list(tree)
        self._phases = phases
        self.panel = load_panel()
        self.layout = load_layout()
        self.params = load_vehicle_params()
        arm_cfg = load_arm_config()
        self.kin = ArmKinematics(arm_cfg)
        self._jaw_marker_size_m = arm_cfg.marker.size_m
        cams = load_camera_config()
        self._intrinsics = {"front": cams.front.intrinsics(), "stereo_left": cams.stereo.intrinsics()}
        images = (
            self.options.image_period_s is not None
            and perception != "model"
            and isinstance(inner, CameraFeed)
        )
        self._camera_feed = inner if images else None
        static = [
            (BODY, "front", T_body_front_camera(self.layout)),
            (BODY, "stereo_left", T_body_stereo(self.layout, "left")),
            (BODY, "stereo_right", T_body_stereo(self.layout, "right")),
            (BODY, ARM_BASE, T_body_arm_base(self.layout)),
            (WORLD, VIEW, make_T(rot_x(math.pi), np.zeros(3))),
        ]
        # The fixed mounts change never: one message, stamped 0 (valid from the start), written again at
        # every truth sample so that a viewer joining a live run late has them.
        zero = stamp(0.0)
        self._static_tf = fm.FrameTransforms(
            transforms=[transform_of_T(zero, parent, child, T) for parent, child, T in static]
        ).encode()
        self._arm_names = [ARM_BASE, *ARM_LINKS, END_EFFECTOR]
        self._arm_q: tuple[float, ...] | None = None
        self._arm_tf = b""
        # The tree state: one JSON fragment per node and status, joined in pre-order.
        keys = node_keys(self.tree)
        self._fragments = [{s: orjson.dumps(k) + b":" + _STATUS_BYTES[s] for s in STATUSES} for k in keys]
        self._statuses = ["INVALID"] * len(self.tree)
        self._nodes_json = b"{" + b",".join(f["INVALID"] for f in self._fragments) + b"}"
        self._next_transform_s = -math.inf
        self._next_image_s = -math.inf
        self._last_image_t: dict[str, float] = {}
        self._last_nav: Any = None
        self._last_arm: Any = None
        self._phase_seen: list[str] = []  # the status of each phase entry of the report, as logged
        self._open_phases: list[int] = []  # the entries logged as started, not yet as ended
        self._started = False
        for sink in self.sinks:
            for spec in channel_schemas(self.tree):
                sink.add_channel(*spec)
        if len(self.sinks) == 1:
            self._write = self.sinks[0].write  # type: ignore[method-assign]   # one call less per message

    # -- writing ------------------------------------------------------------------------------------
    def _write(self, topic: str, t_s: float, data: bytes) -> None:
        for sink in self.sinks:
            sink.write(topic, t_s, data)

    def _log(self, t_s: float, level: fm.LogLevel, name: str, message: str) -> None:
        self._write(TOPIC_LOG, t_s, log_message(t_s, level, name, message))

    def __call__(self, msg: Mapping[str, Any], segment: Any, truth: Any) -> None:
        t_s = float(msg["t_s"])
        if not self._started:
            self._started = True
            self._write(TOPIC_SCENE, t_s, scene_update(self.panel, self.layout, self.params, t_s))
        self._tree_state(msg, t_s)
        self._logs(msg, segment, t_s)
        seen = getattr(self.vehicle, "seen", {})
        if t_s >= self._next_transform_s - 1e-9 or msg["kind"] == "end":
            self._next_transform_s = t_s + self.options.transform_period_s
            self._estimate_frames(seen, t_s)
        if truth is not None and isinstance(truth, Mapping) and "vehicle" in truth:
            self._truth_frames(seen, truth, t_s)
        if self._camera_feed is not None and t_s >= self._next_image_s - 1e-9:
            self._next_image_s = t_s + self.options.image_period_s  # type: ignore[operator]
            self._images()

    def _tree_state(self, msg: Mapping[str, Any], t_s: float) -> None:
        changes = msg.get("status") or ()
        if changes:
            statuses, fragments = self._statuses, self._fragments
            for index, status in changes:
                statuses[index] = status
            self._nodes_json = (
                b"{" + b",".join(f[s] for f, s in zip(fragments, statuses, strict=True)) + b"}"
            )
        head = orjson.dumps({"t_s": t_s, "tick": msg.get("tick"), "phase": msg.get("phase")})
        self._write(TOPIC_TREE_STATE, t_s, b"%b,\"nodes\":%b}" % (head[:-1], self._nodes_json))

    def _logs(self, msg: Mapping[str, Any], segment: Any, t_s: float) -> None:
        if self._phases is not None:
            phases = self._phases()
            seen = self._phase_seen
            if len(phases) > len(seen):
                for entry in phases[len(seen):]:
                    seen.append("RUNNING")
                    self._open_phases.append(len(seen) - 1)
                    self._log(entry.start_s, fm.LogLevel.Info, "phase", f"phase {entry.name} started")
            if self._open_phases:
                for i in list(self._open_phases):
                    entry = phases[i]
                    if entry.status != "RUNNING":
                        seen[i] = entry.status
                        self._open_phases.remove(i)
                        at = entry.end_s if entry.end_s is not None else t_s
                        level = _LEVEL.get(entry.status, fm.LogLevel.Info)
                        self._log(at, level, "phase", f"phase {entry.name} {entry.status}")
        for f in msg.get("failures") or ():
            self._log(
                float(f.get("t_s", t_s)),
                fm.LogLevel.Error,
                "failure",
                f"{f['reason']} at {f['node']}: {f['message']}",
            )
        for fault in getattr(segment, "faults", ()) or ():
            text = (
                ", ".join(f"{k}={v}" for k, v in fault.items())
                if isinstance(fault, Mapping)
                else str(fault)
            )
            self._log(t_s, fm.LogLevel.Warning, "fault", f"fault injected: {text}")
        for _, events in (getattr(segment, "reads", {}) or {}).get("events", ()):
            for e in events:
                detail = f": {e['detail']}" if e.get("detail") else ""
                self._log(
                    float(e["t_s"]),
                    fm.LogLevel.Warning if e["kind"] == "fault" else fm.LogLevel.Info,
                    "event",
                    f"vehicle {e['kind']}{detail}",
                )
        if msg.get("kind") == "end":
            result = msg.get("result") or {}
            status = result.get("status")
            level = fm.LogLevel.Info if status == "SUCCESS" else fm.LogLevel.Error
            self._log(t_s, level, "run", f"run ended: {status}")

    def _estimate_frames(self, seen: Mapping[str, Any], t_s: float) -> None:
        nav = seen.get("nav")
        if nav is None or nav is self._last_nav:
            return
        self._last_nav = nav
        ts = stamp(t_s)
        p, rpy = _xyz(nav.position_m), _xyz(nav.rpy_rad)
        transforms = [frame_transform(ts, WORLD, BODY, p, quaternion_from_rpy(*rpy[:3]))]
        lm = nav.landmark
        homing: dict[str, Any] = {"t_s": t_s}
        if lm is not None:
            lp, lr = _xyz(lm.position_m), _xyz(lm.rpy_rad)
            transforms.append(frame_transform(ts, WORLD, PANEL, lp, quaternion_from_rpy(*lr[:3])))
            homing["estimate"] = homing_error(lp, lr, p, rpy[2], self.layout.docked_x_m)
        self._write(TOPIC_TF, t_s, fm.FrameTransforms(transforms=transforms).encode())
        arm = seen.get("arm")
        if arm is not None and arm is not self._last_arm:
            self._last_arm = arm
            self._write(TOPIC_TF, t_s, self._arm_frames(t_s, arm.joint_positions_rad))
        if lm is not None:
            self._write(TOPIC_HOMING_ERROR, t_s, orjson.dumps(homing))

    def _arm_frames(self, t_s: float, q_rad: Sequence[float]) -> bytes:
        """The arm's chain, arm_base -> arm_link1 -> ... -> end_effector, at joints ``q_rad``, as a
        FrameTransforms message (made again only when the joints changed, stamped then)."""
        q = tuple(float(v) for v in q_rad)
        if q != self._arm_q:
            frames = self.kin.fk_all(np.asarray(q))  # T_base_0 (identity), T_base_1 ... T_base_ee
            ts = stamp(t_s)
            names = self._arm_names
            self._arm_q = q
            self._arm_tf = fm.FrameTransforms(
                transforms=[
                    transform_of_T(ts, names[i - 1], names[i], inv_T(frames[i - 1]) @ frames[i])
                    for i in range(1, len(frames))
                ]
            ).encode()
        return self._arm_tf

    def _truth_frames(self, seen: Mapping[str, Any], truth: Mapping[str, Any], t_s: float) -> None:
        t_truth = float(truth.get("t_s", t_s))
        ts = stamp(t_truth)
        v = truth["vehicle"]
        rpy = _xyz(v["rpy_rad"])
        q = quaternion_from_rpy(*rpy[:3])
        transforms = [frame_transform(ts, WORLD, BODY_TRUTH, v["position_m"], q)]
        panel = truth.get("panel")
        homing: dict[str, Any] = {"t_s": t_truth}
        if panel is not None:
            transforms.append(
                frame_transform(
                    ts,
                    WORLD,
                    PANEL_TRUTH,
                    panel["position_m"],
                    quaternion_from_rpy(0.0, 0.0, float(panel["yaw_rad"])),
                )
            )
            homing["truth"] = homing_error(
                panel["position_m"],
                (0.0, 0.0, panel["yaw_rad"]),
                v["position_m"],
                float(rpy[2]),
                self.layout.docked_x_m,
            )
        self._write(TOPIC_TF, t_truth, fm.FrameTransforms(transforms=transforms).encode())
        self._write(TOPIC_TF, t_truth, self._static_tf)
        arm = truth.get("arm")
        if seen.get("arm") is None and isinstance(arm, Mapping) and "q_estimated_rad" in arm:
            self._write(TOPIC_TF, t_truth, self._arm_frames(t_truth, arm["q_estimated_rad"]))
        elif self._arm_tf:
            self._write(TOPIC_TF, t_truth, self._arm_tf)
        self._write(
            TOPIC_POSE_TRUTH,
            t_truth,
            fm.PoseInFrame(timestamp=ts, frame_id=WORLD, pose=pose(v["position_m"], q)).encode(),
        )
        if panel is not None:
            self._write(TOPIC_HOMING_ERROR, t_truth, orjson.dumps(homing))
        nav = seen.get("nav")
        if nav is not None:
            # The estimate's pose and odometry beside the truth's, at the truth's rate (its frame above).
            ts_nav = stamp(float(nav.t_s))
            nav_pose = pose(nav.position_m, quaternion_from_rpy(*_xyz(nav.rpy_rad)[:3]))
            estimate = fm.PoseInFrame(timestamp=ts_nav, frame_id=WORLD, pose=nav_pose)
            self._write(TOPIC_POSE_ESTIMATE, t_truth, estimate.encode())
            self._write(TOPIC_ODOMETRY, t_truth, self._odometry(nav, ts_nav, nav_pose))

    def _odometry(self, nav: Any, ts: Timestamp, nav_pose: fm.Pose) -> bytes:
        return fm.Odometry(
            timestamp=ts,
            frame_id=WORLD,
            body_frame_id=BODY,
            pose=nav_pose,
            linear_velocity=vector3(nav.velocity_mps),
            angular_velocity=vector3(nav.angular_velocity_radps),
            pose_covariance=_six_by_six(nav.position_covariance),
            velocity_covariance=_six_by_six(nav.velocity_covariance),
        ).encode()

    def _images(self) -> None:
        feed = self._camera_feed
        assert feed is not None
        for image in feed.latest_images():
            camera = image.camera
            if camera not in self._intrinsics or self._last_image_t.get(camera) == image.t_s:
                continue
            self._last_image_t[camera] = image.t_s
            self._image(image)

    def _image(self, image: CameraImage) -> None:
        camera, t_s = image.camera, float(image.t_s)
        ok, jpeg = cv2.imencode(
            ".jpg", image.image, [cv2.IMWRITE_JPEG_QUALITY, int(self.options.jpeg_quality)]
        )
        if not ok:
            return
        ts = stamp(t_s)
        intr = self._intrinsics[camera]
        self._write(
            f"/camera/{camera}/image",
            t_s,
            fm.CompressedImage(timestamp=ts, frame_id=camera, data=jpeg.tobytes(), format="jpeg").encode(),
        )
        self._write(f"/camera/{camera}/calibration", t_s, calibration(camera, intr, ts))
        perception = self._inner.perception
        detections = []
        for kind in _DETECTIONS_BY_CAMERA.get(camera, ()):
            det = perception.latest(kind)
            if det is not None and det.camera == camera and abs(float(det.t_s) - t_s) < 1e-6:
                detections.append(det)
        self._write(
            f"/camera/{camera}/annotations",
            t_s,
            detection_annotations(detections, intr, self.panel, self._jaw_marker_size_m, ts),
        )
