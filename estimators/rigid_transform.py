"""Optimal rigid transform between two matched point sets, by SVD (paper eqs. 7-11; Arun et al. 1987).

Given points ``A`` (detected, e.g. triangulated valve marks) and their matches ``B`` (the model), find R, t
minimising sum ||R a_i + t - b_i||^2, so that ``B = R A + t`` (eq. 7)::

    R, t = rigid_transform(A, B)

The reflection case (det(R) < 0, which SVD produces for noisy or near-planar data) is corrected by
flipping the sign of the last singular vector, so R is always a proper rotation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array


class DegeneratePointsError(ValueError):
    """Fewer than three points, or all of them collinear: the rotation is not determined."""


def rigid_transform(A: ArrayLike, B: ArrayLike, *, collinear_tol_m: float = 1e-9) -> tuple[Array, Array]:
    """Rotation R (3 x 3) and translation t (3,) with B ~ R A + t, for (N, 3) matched points, N >= 3."""
    A = np.asarray(A, dtype=float).reshape(-1, 3)
    B = np.asarray(B, dtype=float).reshape(-1, 3)
    if A.shape != B.shape:
        raise DegeneratePointsError(f"point sets differ in size: {A.shape[0]} and {B.shape[0]}")
    if A.shape[0] < 3:
        raise DegeneratePointsError(f"need at least 3 matched points, got {A.shape[0]}")
    C_A = A.mean(axis=0)
    C_B = B.mean(axis=0)
    A0 = A - C_A
    B0 = B - C_B
    # Collinear (or coincident) points leave the rotation about their line free.
    if np.linalg.svd(A0, compute_uv=False)[1] <= collinear_tol_m * max(1.0, np.abs(A0).max()):
        raise DegeneratePointsError("points are collinear: the rotation is not determined")
    H = A0.T @ B0                                  # eq. (8)
    U, _, Vt = np.linalg.svd(H)                    # eq. (9)
    V = Vt.T
    R = V @ U.T                                    # eq. (10)
    if np.linalg.det(R) < 0.0:                     # reflection: flip the least significant axis
        V[:, 2] *= -1.0
        R = V @ U.T
    t = -R @ C_A + C_B                             # eq. (11)
    return R, t
