"""Compiled kernels of the stub's polygon rendering (:mod:`iauv.vehicles.stub.render`).

A camera frame draws a dozen small polygons (the structure, the lower plate, three rings per funnel, the
painted marks); each is clipped to the near plane and shrunk by OpenCV's half-pixel fill bias before it
is filled. In numpy each of those steps is a handful of array calls on a few dozen vertices, and the calls
cost more than their arithmetic (about a tenth of a simulated mission with rendered images). These
functions do the same arithmetic in scalar loops compiled by numba (``cache=True``, as
:mod:`iauv.perception.modelled_kernels`).

They are exact replacements: every value is computed with the same IEEE operations in the same order as
the numpy code they replace (products and sums of two terms, one division, one square root; numba does not
fuse or reorder floating-point operations unless asked to), so the polygons, and therefore the pixels, are
the same to the last bit. The one reduction numpy does through BLAS (the polygon's signed area, whose sign
and size only are used) is flagged back to the caller when it is too close to its decision thresholds for a
different summation order to be certainly harmless.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def clip_near(P, near_m):  # pragma: no cover - compiled
    """Sutherland-Hodgman clip of a planar polygon ``P`` (M x 3, camera frame) to ``z >= near_m``, as
    :func:`iauv.vehicles.stub.render.clip_polygon_near`. Returns the clipped vertices (possibly none)."""
    n = P.shape[0]
    out = np.empty((2 * n, 3))
    m = 0
    for i in range(n):
        j = (i + 1) % n
        a_in = P[i, 2] >= near_m
        b_in = P[j, 2] >= near_m
        if a_in:
            out[m, 0] = P[i, 0]
            out[m, 1] = P[i, 1]
            out[m, 2] = P[i, 2]
            m += 1
        if a_in != b_in:
            s = (near_m - P[i, 2]) / (P[j, 2] - P[i, 2])
            for k in range(3):
                out[m, k] = P[i, k] + s * (P[j, k] - P[i, k])     # a + s (b - a)
            m += 1
    return out[:m]


@njit(cache=True)
def shrink(P, offset_px):  # pragma: no cover - compiled
    """:func:`iauv.vehicles.stub.render.shrink_polygon` of a polygon ``P`` (M x 2, M >= 3, offset != 0).

    Returns ``(shrunk, status)``: status 0 with the shrunk polygon; 1 when the polygon is degenerate (|twice
    its area| < 1e-9: the caller returns it unchanged); -1 (and ``P``) when twice the area, summed here in
    another order than numpy's ``dot``, is too near 0 or 1e-9 to be sure of its sign or of the threshold
    (the caller then computes it with numpy)."""
    n = P.shape[0]
    area2 = 0.0
    size = 0.0
    for i in range(n):
        j = (i + 1) % n
        a = P[i, 0] * P[j, 1]
        b = P[i, 1] * P[j, 0]
        area2 += a - b
        size += abs(a) + abs(b)
    # The summation order changes the result by at most n eps size (a few 1e-16 size here); beyond
    # 1e-10 size from both decision points, numpy's order decides the same way.
    doubt = 1e-10 * size
    if abs(abs(area2) - 1e-9) <= doubt or abs(area2) <= doubt:
        return P, -1
    if abs(area2) < 1e-9:
        return P, 1
    sign = 1.0 if area2 > 0 else -1.0
    # Unit edges e_i = (P[i+1] - P[i]) / |.| and inward normals (left of the edge, counter-clockwise).
    nx = np.empty(n)
    ny = np.empty(n)
    for i in range(n):
        j = (i + 1) % n
        e0 = P[j, 0] - P[i, 0]
        e1 = P[j, 1] - P[i, 1]
        length = math.sqrt(e0 * e0 + e1 * e1)
        if length == 0.0:
            length = 1.0
        e0 /= length
        e1 /= length
        nx[i] = sign * -e1
        ny[i] = sign * e0
    out = np.empty((n, 2))
    for i in range(n):
        p = i - 1 if i > 0 else n - 1             # the edges meeting at vertex i: i - 1 and i
        b0 = nx[p] + nx[i]
        b1 = ny[p] + ny[i]
        cos_half2 = (1.0 + (nx[p] * nx[i] + ny[p] * ny[i])) / 2.0
        if cos_half2 < 1.0 / 16.0:
            cos_half2 = 1.0 / 16.0
        bis_norm = math.sqrt(b0 * b0 + b1 * b1)
        if bis_norm == 0.0:
            bis_norm = 1.0
        scale = offset_px / math.sqrt(cos_half2)
        out[i, 0] = P[i, 0] + (b0 / bis_norm) * scale
        out[i, 1] = P[i, 1] + (b1 / bis_norm) * scale
    return out, 0
