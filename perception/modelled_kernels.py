"""Compiled kernels of the modelled perception mode (:mod:`perception.modelled`).

A modelled detection is a few products of 4 x 4 transforms and one visibility test on a grid of points;
in numpy each step is an array call of about a microsecond, more than its arithmetic. These functions do
the same in scalar loops compiled by numba (``cache=True``, as :mod:`estimators.ekf_kernels`). Inputs are
float64 arrays; transforms are 4 x 4 homogeneous ``T_a_b`` (the pose of b in a).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def relative_pose(T_world_a, T_a_b, T_world_c):  # pragma: no cover - compiled
    """``T_b_c = (T_world_a T_a_b)^-1 T_world_c``: an object's pose c in a sensor frame b mounted at
    ``T_a_b`` on a body a (``T_a_b`` the identity for a sensor pose given directly)."""
    Rwb = np.empty((3, 3))
    twb = np.empty(3)
    for i in range(3):
        for j in range(3):
            Rwb[i, j] = T_world_a[i, 0] * T_a_b[0, j] + T_world_a[i, 1] * T_a_b[1, j] \
                + T_world_a[i, 2] * T_a_b[2, j]
        twb[i] = T_world_a[i, 0] * T_a_b[0, 3] + T_world_a[i, 1] * T_a_b[1, 3] \
            + T_world_a[i, 2] * T_a_b[2, 3] + T_world_a[i, 3]
    out = np.zeros((4, 4))
    for i in range(3):                       # R_b_c = R_world_b^T R_world_c, t_b_c = R_world_b^T (t_c - t_b)
        for j in range(3):
            out[i, j] = Rwb[0, i] * T_world_c[0, j] + Rwb[1, i] * T_world_c[1, j] \
                + Rwb[2, i] * T_world_c[2, j]
        out[i, 3] = Rwb[0, i] * (T_world_c[0, 3] - twb[0]) + Rwb[1, i] * (T_world_c[1, 3] - twb[1]) \
            + Rwb[2, i] * (T_world_c[2, 3] - twb[2])
    out[3, 3] = 1.0
    return out


@njit(cache=True)
def fraction_in_image(KB, T_camera_frame, points, lower):  # pragma: no cover - compiled
    """The fraction of ``points`` (N x 3, in a frame F) that pass the five in-image conditions of
    :meth:`perception.modelled.ModelledPerception._fraction_in_image`: ``v = (R p + t) KB >= lower``
    componentwise, with ``T_camera_frame = [R t]`` and ``KB`` (3 x 5) the camera's bounds."""
    n = points.shape[0]
    inside = 0
    for k in range(n):
        c0 = T_camera_frame[0, 0] * points[k, 0] + T_camera_frame[0, 1] * points[k, 1] \
            + T_camera_frame[0, 2] * points[k, 2] + T_camera_frame[0, 3]
        c1 = T_camera_frame[1, 0] * points[k, 0] + T_camera_frame[1, 1] * points[k, 1] \
            + T_camera_frame[1, 2] * points[k, 2] + T_camera_frame[1, 3]
        c2 = T_camera_frame[2, 0] * points[k, 0] + T_camera_frame[2, 1] * points[k, 1] \
            + T_camera_frame[2, 2] * points[k, 2] + T_camera_frame[2, 3]
        ok = True
        for j in range(KB.shape[1]):
            if c0 * KB[0, j] + c1 * KB[1, j] + c2 * KB[2, j] < lower[j]:
                ok = False
                break
        if ok:
            inside += 1
    return inside / n if n > 0 else 0.0


@njit(cache=True)
def perturbed_pose(T_camera_object, noise):  # pragma: no cover - compiled
    """The pose with the modelled detection noise ``noise = [dx dy dz rx ry rz]``: the position moved by
    ``d`` along the camera axes and the rotation turned by ``exp([r]x)`` (Rodrigues' formula) about them,
    ``R = exp([r]x) R_hat``, the convention of :class:`vehicles.hal.Detection`'s covariance."""
    rx, ry, rz = noise[3], noise[4], noise[5]
    theta = math.sqrt(rx * rx + ry * ry + rz * rz)
    dR = np.eye(3)
    if theta > 0.0:
        kx, ky, kz = rx / theta, ry / theta, rz / theta
        c, s = math.cos(theta), math.sin(theta)
        v = 1.0 - c
        dR[0, 0] = c + kx * kx * v
        dR[0, 1] = kx * ky * v - kz * s
        dR[0, 2] = kx * kz * v + ky * s
        dR[1, 0] = ky * kx * v + kz * s
        dR[1, 1] = c + ky * ky * v
        dR[1, 2] = ky * kz * v - kx * s
        dR[2, 0] = kz * kx * v - ky * s
        dR[2, 1] = kz * ky * v + kx * s
        dR[2, 2] = c + kz * kz * v
    T = np.zeros((4, 4))
    for i in range(3):
        for j in range(3):
            T[i, j] = dR[i, 0] * T_camera_object[0, j] + dR[i, 1] * T_camera_object[1, j] \
                + dR[i, 2] * T_camera_object[2, j]
        T[i, 3] = T_camera_object[i, 3] + noise[i]
    T[3, 3] = 1.0
    return T
