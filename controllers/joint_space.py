"""Joint-space moves of the arm: each joint towards its target at a speed proportional to its error.

::

    qdot = gain (q_target - q)          clipped to each joint's maximum speed

A joint that would move slower than its drivers' minimum speed (the ECA's 0.06 rad/s, 0.2 rad/s for the
jaw rotation, ``vehicles/config/arm.yaml``) moves at the minimum, or stops if one control period at the
minimum would overshoot by more than half a step. A joint within ``tolerance_rad`` of its target stops;
the move is done when every joint is.

>>> from iauv.vehicles.arm_kinematics import load_arm_config
>>> arm = load_arm_config()
>>> qdot, done = joint_rates([0.0, 0.0, 0.0, 0.0], [0.0, 0.1, 0.0, 0.0], 0.1, 1.0, 0.01, arm)
>>> round(float(qdot[1]), 3), done      # 1.0/s x 0.1 rad
(0.1, False)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array
from iauv.vehicles.arm_kinematics import ArmConfig


def joint_rates(q: ArrayLike, q_target: ArrayLike, dt_s: float, gain_per_s: float, tolerance_rad: float,
                arm: ArmConfig) -> tuple[Array, bool]:
    """One control period of a joint-space move; returns ``(qdot, reached)``."""
    err = np.asarray(q_target, dtype=float) - np.asarray(q, dtype=float)
    vmin, vmax = arm.min_speed_radps, arm.max_speed_radps
    qdot = np.clip(gain_per_s * err, -vmax, vmax)
    slow = np.abs(qdot) < vmin
    qdot[slow] = np.where(np.abs(err[slow]) >= 0.5 * vmin[slow] * dt_s, np.sign(err[slow]) * vmin[slow], 0.0)
    done = np.abs(err) <= tolerance_rad
    qdot[done] = 0.0
    return qdot, bool(np.all(done))
