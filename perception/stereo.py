"""Triangulation for the down-looking stereo pair (paper sec. V).

The two cameras of the pair are mounted parallel by construction (``vehicles.layout.T_body_stereo``: the
right camera is the left one moved ``baseline_m`` along its optical x), with the same intrinsics ``K``, so
the images are already rectified: a point seen in both lies on the same image row, and its disparity
``d = u_left - u_right = f_x * baseline_m / z`` is positive and falls as the depth ``z`` grows. No
rectification step is needed; a real pair would be rectified first (``cv2.stereoRectify``) and then handed
to these same functions.

Points are returned in the LEFT camera's optical frame (x right, y down, z forward)::

    P_left, P_right = projection_matrices(K, 0.12)
    points_m = triangulate(K, 0.12, uv_left, uv_right)        # (N, 3), left optical frame

:func:`stereo_pairs_ok` gives the sanity checks on candidate pairs (same row within a tolerance, disparity
positive and inside the depth range) so that a matcher can discard impossible pairings before
triangulating; :func:`triangulate` refuses pairs that fail them with :class:`StereoGeometryError`.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array


class StereoGeometryError(ValueError):
    """A left-right pair cannot be the two views of one point (row mismatch or a bad disparity)."""


def projection_matrices(K: ArrayLike, baseline_m: float) -> tuple[Array, Array]:
    """The 3 x 4 projection matrices ``K [I | 0]`` and ``K [I | -b e_x]`` of a parallel pair.

    The right camera sits at ``+baseline_m`` along the left camera's x, so a point ``X`` in the left frame
    is at ``X - (b, 0, 0)`` in the right frame.
    """
    K = np.asarray(K, dtype=float).reshape(3, 3)
    P_left = K @ np.hstack([np.eye(3), np.zeros((3, 1))])
    P_right = K @ np.hstack([np.eye(3), np.array([[-float(baseline_m)], [0.0], [0.0]])])
    return P_left, P_right


def disparity_range_px(K: ArrayLike, baseline_m: float, min_depth_m: float,
                       max_depth_m: float) -> tuple[float, float]:
    """The disparities ``f_x b / z`` of the far and near depth limits: ``(d_min, d_max)``."""
    fx = float(np.asarray(K, dtype=float).reshape(3, 3)[0, 0])
    return fx * baseline_m / max_depth_m, fx * baseline_m / min_depth_m


def stereo_pairs_ok(uv_left: ArrayLike, uv_right: ArrayLike, *, max_row_error_px: float,
                    min_disparity_px: float, max_disparity_px: float = np.inf) -> np.ndarray:
    """Boolean mask: which pairs ``(uv_left[i], uv_right[i])`` pass the epipolar and disparity checks."""
    L = np.asarray(uv_left, dtype=float).reshape(-1, 2)
    R = np.asarray(uv_right, dtype=float).reshape(-1, 2)
    if L.shape != R.shape:
        raise StereoGeometryError(f"left and right point counts differ: {L.shape[0]} and {R.shape[0]}")
    disparity = L[:, 0] - R[:, 0]
    row_error = np.abs(L[:, 1] - R[:, 1])
    return (row_error <= max_row_error_px) & (disparity >= min_disparity_px) & (disparity <= max_disparity_px)


def triangulate(K: ArrayLike, baseline_m: float, uv_left: ArrayLike, uv_right: ArrayLike, *,
                max_row_error_px: float = 2.0, min_disparity_px: float = 0.5) -> Array:
    """3D points (N, 3), in the left camera frame, of N matched pixel pairs.

    Uses ``cv2.triangulatePoints`` (linear DLT) with the two projection matrices of
    :func:`projection_matrices`. Raises :class:`StereoGeometryError` if any pair is more than
    ``max_row_error_px`` off the same row or has a disparity below ``min_disparity_px`` (a point at or
    beyond infinity, or a wrong match).
    """
    L = np.asarray(uv_left, dtype=float).reshape(-1, 2)
    R = np.asarray(uv_right, dtype=float).reshape(-1, 2)
    ok = stereo_pairs_ok(L, R, max_row_error_px=max_row_error_px, min_disparity_px=min_disparity_px)
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        raise StereoGeometryError(
            f"pair {bad} fails the stereo checks: row error {abs(L[bad, 1] - R[bad, 1]):.2f} px, "
            f"disparity {L[bad, 0] - R[bad, 0]:.2f} px")
    if L.shape[0] == 0:
        return np.zeros((0, 3))
    P_left, P_right = projection_matrices(K, baseline_m)
    X_h = cv2.triangulatePoints(P_left, P_right, L.T.copy(), R.T.copy())   # 4 x N homogeneous
    return (X_h[:3] / X_h[3]).T


def project(K: ArrayLike, points_camera_m: ArrayLike) -> Array:
    """Pinhole projection (no distortion) of (N, 3) points in a camera's optical frame to pixels (N, 2)."""
    K = np.asarray(K, dtype=float).reshape(3, 3)
    X = np.asarray(points_camera_m, dtype=float).reshape(-1, 3)
    uvw = X @ K.T
    return uvw[:, :2] / uvw[:, 2:3]
