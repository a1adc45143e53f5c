"""The approach laws of Palomeras et al., "I-AUV Docking and Intervention in a Subsea Panel", IROS 2014,
Sec. IV, eqs. (5)-(6), as pure functions.

To reach the *approach waypoint* (2 m in front of the panel, at its depth) the vehicle is asked to hold the
heading towards the waypoint (eq. 5) and the waypoint's depth on the pose controller, and, once that heading
is nearly reached, a surge speed on the velocity controller (eq. 6)::

    dx = x' - x,   dy = y' - y,   psi_e = atan2(dy, dx)                                    (5)
    u' = min(sqrt(dx^2 + dy^2) / approach_factor, 1) * (1 - |e| / angle_error) * max_surge   (6)

The paper calls ``psi_e`` the "orientation error" but eq. (5) gives the desired heading, the bearing to
the waypoint in the world. What gates and scales the surge in eq. (6) is the *heading error* ``e``: that
bearing minus the current yaw, wrapped to [-pi, pi). Surge is zero while ``|e| >= angle_error``.
The waypoint is reached when the Euclidean distance to it is below a tolerance (0.5 m in the paper).

Defaults come from the ``approach:`` section of ``controllers/gains.yaml`` (angle_error 0.3 rad,
approach_factor 4, max_surge 0.6 m/s, tolerance 0.5 m, all from the paper).

>>> round(approach_surge(8.0, 0.0), 3)          # far away, on heading: full max_surge
0.6
>>> round(approach_surge(2.0, 0.15), 3)         # 2 m / 4 = 0.5, half the angle_error: 0.5 * 0.5 * 0.6
0.15
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from iauv.controllers.config import ApproachParams, load_gains
from iauv.geometry import wrap_angle


def _defaults() -> ApproachParams:
    return load_gains().approach


def heading_to_waypoint(position: ArrayLike, waypoint: ArrayLike) -> float:
    """Eq. (5): the bearing ``psi_e = atan2(dy, dx)`` from ``position`` to ``waypoint`` (NED, rad).

    This is the desired heading; see :func:`heading_error` for the error that gates the surge.
    """
    p = np.asarray(position, dtype=float)
    w = np.asarray(waypoint, dtype=float)
    return math.atan2(w[1] - p[1], w[0] - p[0])


def heading_error(position: ArrayLike, yaw_rad: float, waypoint: ArrayLike) -> float:
    """The heading error used in eq. (6): bearing to the waypoint minus the current yaw, wrapped."""
    return float(wrap_angle(heading_to_waypoint(position, waypoint) - yaw_rad))


def horizontal_distance(position: ArrayLike, waypoint: ArrayLike) -> float:
    """``sqrt(dx^2 + dy^2)`` of eq. (6)."""
    p = np.asarray(position, dtype=float)
    w = np.asarray(waypoint, dtype=float)
    return math.hypot(w[0] - p[0], w[1] - p[1])


def approach_surge(distance_m: float, heading_error_rad: float, angle_error_rad: float | None = None,
                   approach_factor: float | None = None, max_surge_mps: float | None = None) -> float:
    """Eq. (6): the surge setpoint (m/s) for a horizontal distance and heading error.

    Zero when ``|heading_error_rad| >= angle_error_rad``; otherwise the product of a distance ramp (full
    speed beyond ``approach_factor`` metres) and a heading ramp (full speed on heading).
    """
    d = _defaults() if None in (angle_error_rad, approach_factor, max_surge_mps) else None
    angle_error = d.angle_error_rad if angle_error_rad is None else float(angle_error_rad)
    factor = d.approach_factor if approach_factor is None else float(approach_factor)
    max_surge = d.max_surge_mps if max_surge_mps is None else float(max_surge_mps)
    if distance_m < 0:
        raise ValueError(f"distance_m must be >= 0, got {distance_m}")
    e = abs(float(heading_error_rad))
    if e >= angle_error:
        return 0.0
    return min(distance_m / factor, 1.0) * (1.0 - e / angle_error) * max_surge   # eq. (6)


def waypoint_reached(position: ArrayLike, waypoint: ArrayLike, tolerance_m: float | None = None) -> bool:
    """True when the Euclidean distance from ``position`` to ``waypoint`` is below ``tolerance_m``
    (over as many coordinates as both give: x, y and z for 3-vectors)."""
    tol = _defaults().waypoint_tolerance_m if tolerance_m is None else float(tolerance_m)
    p = np.asarray(position, dtype=float).ravel()
    w = np.asarray(waypoint, dtype=float).ravel()
    n = min(p.size, w.size)
    return float(np.linalg.norm(w[:n] - p[:n])) < tol


@dataclass(frozen=True)
class ApproachCommand:
    """What the approach asks of the controllers at one instant: a pose on z and yaw, a twist on u."""

    desired_yaw_rad: float
    depth_m: float
    surge_mps: float
    heading_error_rad: float
    distance_m: float


def approach_command(position: ArrayLike, yaw_rad: float, waypoint: ArrayLike,
                     params: ApproachParams | None = None) -> ApproachCommand:
    """Eqs. (5)-(6) together: heading and depth for the pose controller, surge for the velocity one."""
    p = params or _defaults()
    e = heading_error(position, yaw_rad, waypoint)
    dist = horizontal_distance(position, waypoint)
    return ApproachCommand(
        desired_yaw_rad=heading_to_waypoint(position, waypoint),
        depth_m=float(np.asarray(waypoint, dtype=float)[2]),
        surge_mps=approach_surge(dist, e, p.angle_error_rad, p.approach_factor, p.max_surge_mps),
        heading_error_rad=e,
        distance_m=dist,
    )
