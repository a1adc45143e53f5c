"""Rigid-body geometry shared by every layer.

Conventions (see ``docs/architecture.md``): the world frame is NED, the body frame is x forward,
y starboard, z down, and Euler angles are roll-pitch-yaw applied in ZYX order, so
``R_world_body = Rz(yaw) @ Ry(pitch) @ Rx(roll)``. A homogeneous transform ``T_a_b`` (4 x 4) is the pose
of frame b in frame a, the paper's ^aM_b, so ``T_a_c = T_a_b @ T_b_c``.

>>> T = pose_to_T([1.0, 2.0, 3.0], [0.0, 0.0, np.pi / 2])
>>> np.allclose(T[:3, :3] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
True
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def wrap_angle(angle_rad: float | Array) -> float | Array:
    """Wrap an angle (or an array of them) to [-pi, pi)."""
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi if isinstance(angle_rad, np.ndarray) \
        else (float(angle_rad) + math.pi) % (2.0 * math.pi) - math.pi


def rot_x(a: float) -> Array:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> Array:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> Array:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _three_floats(values: ArrayLike) -> list[float]:
    """Three values as Python floats (a list of three floats is taken as it is)."""
    if isinstance(values, list) and len(values) == 3 and all(type(v) is float for v in values):
        return values
    if isinstance(values, np.ndarray):
        return values.astype(float, copy=False).reshape(3).tolist()
    return [float(v) for v in np.asarray(values, dtype=float).reshape(3)]


def rotation_rows(roll: float, pitch: float, yaw: float) -> list[list[float]]:
    """R_world_body (ZYX) as three rows of Python floats: for callers that rotate a few vectors on floats
    (the controller's pose loop), and the one place the matrix's entries are written."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


def rpy_to_R(rpy_rad: ArrayLike) -> Array:
    """Rotation matrix R_world_body from roll, pitch, yaw (ZYX)."""
    return np.array(rotation_rows(*_three_floats(rpy_rad)))


def R_to_rpy(R: ArrayLike) -> Array:
    """Roll, pitch, yaw (ZYX) of a rotation matrix; pitch in [-pi/2, pi/2]."""
    R = np.asarray(R, dtype=float)
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def make_T(R: ArrayLike, t: ArrayLike) -> Array:
    """Homogeneous transform from a rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


def pose_to_T(position_m: ArrayLike, rpy_rad: ArrayLike) -> Array:
    """Homogeneous transform of a position and a roll-pitch-yaw attitude (built in one array call: this
    runs on every camera frame)."""
    x, y, z = _three_floats(position_m)
    r0, r1, r2 = rotation_rows(*_three_floats(rpy_rad))
    return np.array([[*r0, x], [*r1, y], [*r2, z], [0.0, 0.0, 0.0, 1.0]])


def T_to_pose(T: ArrayLike) -> tuple[Array, Array]:
    """(position_m, rpy_rad) of a homogeneous transform."""
    T = np.asarray(T, dtype=float)
    return T[:3, 3].copy(), R_to_rpy(T[:3, :3])


def inv_T(T: ArrayLike) -> Array:
    """Inverse of a rigid transform, without a general matrix inverse."""
    T = np.asarray(T, dtype=float)
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def transform_points(T: ArrayLike, points: ArrayLike) -> Array:
    """Apply T to an (N, 3) array of points."""
    T = np.asarray(T, dtype=float)
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    return P @ T[:3, :3].T + T[:3, 3]
