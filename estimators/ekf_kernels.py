"""Compiled kernels of the EKF-SLAM's fast path (:class:`estimators.ekf_slam.EkfSlam`, ``structured=True``).

The filter is 12 states (eq. 1), so its matrices are small and a numpy expression of the prediction or of
an update costs a dozen array calls of about a microsecond each, far more than the arithmetic. These
functions do the same arithmetic in scalar loops compiled by numba (``cache=True``: the machine code is
kept beside this file after the first run, so later processes load it instead of compiling). They work
in place on the filter's ``P`` (12 x 12, C order) and ``x`` (12 x 1), and they use the structure of the
paper's matrices instead of multiplying by them:

- prediction, eq. (2): ``F = I + E`` where ``E`` is only ``Rot t`` in the position-velocity block, so
  ``F P F^T`` changes only the position rows and columns of ``P``;
- DVL, depth and GPS, eq. (3): ``H`` selects a contiguous block of the state, so ``P H^T`` is a column
  block of ``P`` and ``H P H^T`` a diagonal block;
- landmark, eqs. (3)-(4): ``H = [[-Rot^T, 0, Rot^T, 0], [0, 0, 0, I]]`` is applied as those blocks.

Every update goes through the Cholesky factor ``L`` of the innovation covariance ``S``: with ``w = L^-1 y``
and ``M^T = L^-1 (P H^T)^T``, the Mahalanobis distance is ``d^2 = w^T w``, ``x += M w`` (``= K y``) and
``P -= M M^T`` (``= K S K^T``, the optimal-gain covariance update). Each kernel writes only the upper
triangle of ``P`` and mirrors it, so ``P`` stays exactly symmetric.

The numpy and filterpy implementation of the same equations (``structured=False``) is the reference: the
tests run both side by side and compare them step by step, gate decisions included.

The gate's threshold is passed in; an update is applied only when ``d^2 <= gate`` (a NaN ``d^2`` never
is). Each update kernel returns ``(status, d2, y, S)``: ``status`` is :data:`APPLIED`, :data:`REJECTED`
or :data:`NOT_POSITIVE_DEFINITE` (``S`` has no Cholesky factor; nothing was changed).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

APPLIED = 0
REJECTED = 1
NOT_POSITIVE_DEFINITE = 2

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def rotation(roll, pitch, yaw):  # pragma: no cover - compiled
    """Rot = R_world_body (ZYX), as :func:`iauv.geometry.rotation_rows`."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    R = np.empty((3, 3))
    R[0, 0] = cy * cp
    R[0, 1] = cy * sp * sr - sy * cr
    R[0, 2] = cy * sp * cr + sy * sr
    R[1, 0] = sy * cp
    R[1, 1] = sy * sp * sr + cy * cr
    R[1, 2] = sy * sp * cr - cy * sr
    R[2, 0] = -sp
    R[2, 1] = cp * sr
    R[2, 2] = cp * cr
    return R


@njit(cache=True)
def predict(P, x, roll, pitch, yaw, t, sigma2, ahrs_noise):  # pragma: no cover - compiled
    """x = F x, P = F P F^T + G Sigma G^T of eq. (2) over ``t`` seconds, in place, with Rot of the AHRS
    attitude ``roll pitch yaw``.

    ``sigma2`` is the variances ``[Sigma_n (3), Sigma_a (3)]``. G = [[Rot t^2/2, -Ja], [I t, 0]] with
    ``-Ja = [a]x W(rpy)``, ``a = Rot v t`` and ``W`` of :func:`estimators.ekf_slam.rpy_rates_to_world`
    (the AHRS term, only if ``ahrs_noise``).
    """
    Rot = rotation(roll, pitch, yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    A = np.empty((3, 3))                     # Rot t, the block of F
    for i in range(3):
        for j in range(3):
            A[i, j] = Rot[i, j] * t
    a0 = A[0, 0] * x[3, 0] + A[0, 1] * x[4, 0] + A[0, 2] * x[5, 0]     # a = Rot v t
    a1 = A[1, 0] * x[3, 0] + A[1, 1] * x[4, 0] + A[1, 2] * x[5, 0]
    a2 = A[2, 0] * x[3, 0] + A[2, 1] * x[4, 0] + A[2, 2] * x[5, 0]
    # C = F P differs from P only in the position rows: C[0:3] = P[0:3] + A P[3:6].
    C = np.empty((3, 12))
    for i in range(3):
        for j in range(12):
            C[i, j] = P[i, j] + A[i, 0] * P[3, j] + A[i, 1] * P[4, j] + A[i, 2] * P[5, j]
    # F P F^T = C F^T differs from C only in the position columns: += C[:, 3:6] A^T. Rows 3..11 of the
    # upper triangle are unchanged (their columns j >= i >= 3 are not position columns).
    for i in range(3):
        for j in range(i, 12):
            v = C[i, j]
            if j < 3:
                v += C[i, 3] * A[j, 0] + C[i, 4] * A[j, 1] + C[i, 5] * A[j, 2]
            P[i, j] = v
    # Q = G Sigma G^T on the vehicle block.
    G = np.zeros((6, 6))
    h = 0.5 * t
    for i in range(3):
        for j in range(3):
            G[i, j] = A[i, j] * h
        G[3 + i, i] = t
    if ahrs_noise:
        w00 = cy * cp
        w10 = sy * cp
        G[0, 3] = -a2 * w10 - a1 * sp
        G[0, 4] = -a2 * cy
        G[0, 5] = a1
        G[1, 3] = a2 * w00 + a0 * sp
        G[1, 4] = -a2 * sy
        G[1, 5] = -a0
        G[2, 3] = -a1 * w00 + a0 * w10
        G[2, 4] = a1 * sy + a0 * cy
    for i in range(6):
        for j in range(i, 6):
            q = 0.0
            for k in range(6):
                q += G[i, k] * sigma2[k] * G[j, k]
            P[i, j] += q
    for i in range(6):
        for j in range(i + 1, 12):
            P[j, i] = P[i, j]
    x[0, 0] += a0
    x[1, 0] += a1
    x[2, 0] += a2


@njit(cache=True)
def _gated_apply(P, x, PHt, S, y, gate):  # pragma: no cover - compiled
    """The gated update common to all measurements, given ``P H^T`` (12 x m), ``S`` (m x m, exactly
    symmetric) and ``y`` (m); see the module docstring. Returns (status, d2)."""
    n = P.shape[0]
    m = S.shape[0]
    L = np.zeros((m, m))                     # S = L L^T
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return NOT_POSITIVE_DEFINITE, math.nan
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    w = np.empty(m)                          # w = L^-1 y
    d2 = 0.0
    for r in range(m):
        s = y[r]
        for k in range(r):
            s -= L[r, k] * w[k]
        w[r] = s / L[r, r]
        d2 += w[r] * w[r]
    if not d2 <= gate:
        return REJECTED, d2
    Mt = np.empty((m, n))                    # M^T = L^-1 (P H^T)^T
    for i in range(n):
        for r in range(m):
            s = PHt[i, r]
            for k in range(r):
                s -= L[r, k] * Mt[k, i]
            Mt[r, i] = s / L[r, r]
    for i in range(n):
        s = 0.0
        for k in range(m):
            s += Mt[k, i] * w[k]
        x[i, 0] += s                         # x += K y
        for j in range(i, n):
            s = 0.0
            for k in range(m):
                s += Mt[k, i] * Mt[k, j]
            P[i, j] -= s                     # P -= K S K^T
    for i in range(n):
        for j in range(i + 1, n):
            P[j, i] = P[i, j]
    return APPLIED, d2


@njit(cache=True)
def update_block(P, x, start, z, R, gate):  # pragma: no cover - compiled
    """A measurement of the state block ``x[start:start + m]`` (DVL velocity, depth, GPS north-east),
    eq. (3) with ``H`` selecting that block: ``y = z - x[block]``, ``P H^T = P[:, block]``,
    ``S = P[block, block] + R``. ``z`` is (m, 1)."""
    n = P.shape[0]
    m = z.shape[0]
    y = np.empty((m, 1))
    S = np.empty((m, m))
    PHt = np.empty((n, m))
    for r in range(m):
        y[r, 0] = z[r, 0] - x[start + r, 0]
        for c in range(r, m):
            S[r, c] = P[start + r, start + c] + R[r, c]
            S[c, r] = S[r, c]
    for i in range(n):
        for r in range(m):
            PHt[i, r] = P[i, start + r]
    status, d2 = _gated_apply(P, x, PHt, S, y[:, 0], gate)
    return status, d2, y, S


@njit(cache=True)
def update_landmark(P, x, roll, pitch, yaw, z, R, sigma_a2, ahrs_noise, gate):  # pragma: no cover - compiled
    """A panel detection, eqs. (3)-(4): ``z = [Rot^T (l_p - p), l_a]`` (6, 1) with the detection noise
    ``R`` (6 x 6, without the AHRS part), Rot of the AHRS attitude ``roll pitch yaw``.

    The AHRS noise is added to R as in :meth:`estimators.ekf_slam.EkfSlam.landmark_noise` (which documents
    the Jacobian ``Ja``); the angle residuals are wrapped, and so are the landmark angles after the update.
    """
    Rot = rotation(roll, pitch, yaw)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    # h_p = Rot^T (l_p - p), the predicted panel position in the body frame.
    dx = x[6, 0] - x[0, 0]
    dy = x[7, 0] - x[1, 0]
    dz = x[8, 0] - x[2, 0]
    hp = np.empty(3)
    for r in range(3):
        hp[r] = Rot[0, r] * dx + Rot[1, r] * dy + Rot[2, r] * dz
    y = np.empty((6, 1))
    for r in range(3):
        y[r, 0] = z[r, 0] - hp[r]
        e = z[3 + r, 0] - x[9 + r, 0]
        if e >= math.pi or e < -math.pi:
            e = (e + math.pi) % _TWO_PI - math.pi
        y[3 + r, 0] = e
    # R_eff = R + Ja Sigma_a Ja^T.
    R_eff = np.empty((6, 6))
    for r in range(6):
        for c in range(6):
            R_eff[r, c] = R[r, c]
    if ahrs_noise:
        h0, h1, h2 = hp[0], hp[1], hp[2]
        e11, e12, e21, e22 = cr, sr * cp, -sr, cr * cp
        cl, tl = math.cos(z[4, 0]), math.tan(z[4, 0])
        ca, sa = math.cos(z[5, 0]), math.sin(z[5, 0])
        u0, u1 = ca * cy * cp + sa * sy * cp, -ca * sy + sa * cy
        Ja = np.array([
            [0.0, h2 * e11 - h1 * e21, h2 * e12 - h1 * e22],
            [-h2, h0 * e21, h2 * sp + h0 * e22],
            [h1, -h0 * e11, -h1 * sp - h0 * e12],
            [u0 / cl, u1 / cl, 0.0],
            [-sa * cy * cp + ca * sy * cp, sa * sy + ca * cy, 0.0],
            [tl * u0 - sp, tl * u1, 1.0],
        ])
        for r in range(6):
            for c in range(6):
                R_eff[r, c] += (Ja[r, 0] * sigma_a2[0] * Ja[c, 0] + Ja[r, 1] * sigma_a2[1] * Ja[c, 1]
                                + Ja[r, 2] * sigma_a2[2] * Ja[c, 2])
    # P H^T (12 x 6): position rows of H are -Rot^T on p and Rot^T on l_p; the angle rows select l_a.
    n = P.shape[0]
    PHt = np.empty((n, 6))
    for i in range(n):
        for r in range(3):
            PHt[i, r] = (Rot[0, r] * (P[i, 6] - P[i, 0]) + Rot[1, r] * (P[i, 7] - P[i, 1])
                         + Rot[2, r] * (P[i, 8] - P[i, 2]))
            PHt[i, 3 + r] = P[i, 9 + r]
    # S = H P H^T + R_eff, upper triangle mirrored.
    S = np.empty((6, 6))
    for r in range(6):
        for c in range(r, 6):
            if r < 3:
                v = (Rot[0, r] * (PHt[6, c] - PHt[0, c]) + Rot[1, r] * (PHt[7, c] - PHt[1, c])
                     + Rot[2, r] * (PHt[8, c] - PHt[2, c]))
            else:
                v = PHt[6 + r, c]
            S[r, c] = v + 0.5 * (R_eff[r, c] + R_eff[c, r])
            S[c, r] = S[r, c]
    status, d2 = _gated_apply(P, x, PHt, S, y[:, 0], gate)
    if status == APPLIED:
        for r in range(9, 12):
            a = x[r, 0]
            if a >= math.pi or a < -math.pi:
                x[r, 0] = (a + math.pi) % _TWO_PI - math.pi
    return status, d2, y, S


@njit(cache=True)
def landmark_measurement(T_body_camera, T_camera_panel, covariance, roll, pitch, yaw):  # pragma: no cover
    """z (6,) and R (6 x 6) of one panel detection, as :func:`estimators.ekf_slam.landmark_measurement`
    (which documents them): ``z = [R_bc t_cp + t_bc, rpy(Rot R_bc R_cp)]``, ``R = J C J^T`` with
    ``J = diag(R_bc, W(z_a)^-1 Rot R_bc)``, symmetrised."""
    Rot = rotation(roll, pitch, yaw)
    Rwc = np.empty((3, 3))                   # Rot R_body_camera
    for i in range(3):
        for j in range(3):
            Rwc[i, j] = Rot[i, 0] * T_body_camera[0, j] + Rot[i, 1] * T_body_camera[1, j] \
                + Rot[i, 2] * T_body_camera[2, j]
    z = np.empty(6)
    for i in range(3):
        z[i] = T_body_camera[i, 0] * T_camera_panel[0, 3] + T_body_camera[i, 1] * T_camera_panel[1, 3] \
            + T_body_camera[i, 2] * T_camera_panel[2, 3] + T_body_camera[i, 3]
    Rwp = np.empty((3, 3))                   # R_world_panel
    for i in range(3):
        for j in range(3):
            Rwp[i, j] = Rwc[i, 0] * T_camera_panel[0, j] + Rwc[i, 1] * T_camera_panel[1, j] \
                + Rwc[i, 2] * T_camera_panel[2, j]
    # rpy of R_world_panel, as iauv.geometry.R_to_rpy.
    z[4] = -math.asin(max(-1.0, min(1.0, Rwp[2, 0])))
    z[3] = math.atan2(Rwp[2, 1], Rwp[2, 2])
    z[5] = math.atan2(Rwp[1, 0], Rwp[0, 0])
    # J = diag(R_bc, W(z_a)^-1 Rwc), W^-1 as estimators.ekf_slam.world_to_rpy_rates.
    cl, tl = math.cos(z[4]), math.tan(z[4])
    ca, sa = math.cos(z[5]), math.sin(z[5])
    Winv = np.array([[ca / cl, sa / cl, 0.0], [-sa, ca, 0.0], [ca * tl, sa * tl, 1.0]])
    J = np.zeros((6, 6))
    for i in range(3):
        for j in range(3):
            J[i, j] = T_body_camera[i, j]
            J[3 + i, 3 + j] = Winv[i, 0] * Rwc[0, j] + Winv[i, 1] * Rwc[1, j] + Winv[i, 2] * Rwc[2, j]
    JC = np.zeros((6, 6))
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += J[i, k] * covariance[k, j]
            JC[i, j] = s
    R = np.empty((6, 6))
    for i in range(6):
        for j in range(i, 6):
            a = 0.0
            b = 0.0
            for k in range(6):
                a += JC[i, k] * J[j, k]
                b += JC[j, k] * J[i, k]
            R[i, j] = 0.5 * (a + b)
            R[j, i] = R[i, j]
    return z, R
