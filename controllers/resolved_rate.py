"""Resolved-rate control of the 4-DoF arm to Cartesian waypoints (paper sec. VII, eq. 16).

Each control period the controller takes the Cartesian error of the tool point ``x_e = target - p_ee(q)``
(base frame) and maps it to joint velocities through the pseudo-inverse of the arm Jacobian::

    qdot = gain * J_e^+ x_e                                                          (eq. 16)

As in the paper, the arm has 4 DoF, so the waypoints' orientation is ignored: the Jacobian's three
orientation rows are set to zero, which makes ``J_e^+ x_e`` the pseudo-inverse of the 3 x 4 position rows
times the position error (that is what is computed). On top of the paper's law:

- **Damped least squares** near singularities (the stretched arm, the slew axis): ``J^+`` is replaced by
  ``J^T (J J^T + lambda^2 I)^-1`` with a damping that grows as the smallest singular value ``s_min`` falls
  below a threshold ``eps``: ``lambda^2 = (1 - (s_min / eps)^2) lambda_max^2`` (Nakamura & Hanafusa 1986;
  Wampler 1986; the variable damping of Maciejewski & Klein 1988).
- **Joint limits**: a joint within ``limit_margin_rad`` of a limit is not driven further into it; its
  column is removed and the rest re-solved, so the other joints take over the motion where they can.
- **Speed limits**: if any joint would exceed its maximum speed the whole vector (joints 1-3) is scaled
  down, keeping the Cartesian direction.
- **Minimum commanded speeds**: the ECA's drivers do not move a joint slower than 0.06 rad/s (0.2 rad/s
  for the jaw rotation) and raise slower commands to that minimum (``vehicles/stub/arm.py``). A joint
  whose remaining displacement ``(J^+ x_e)_i`` is at least half of what the minimum speed covers in one
  period is commanded at the minimum; below that it is stopped, since one more period would overshoot.
  If that stops every joint before the waypoint tolerance is met, the single joint whose minimum-speed
  step most reduces the predicted error (``|x_e - J_i step|``) is moved, only if it does reduce it. The
  achievable precision is therefore about ``min_speed * dt / 2`` per joint: about 1.5 mrad at 20 Hz.
- **Waypoint tolerance**: within ``waypoint_tolerance_m`` the joints 1-3 are stopped and ``reached`` is
  True (the paper reports a 2 mm mean error between the estimated tool position and the waypoint).
- **Jaw rotation** (joint 4, which does not move the tool point): optionally driven to a target angle
  with a proportional law and the same speed handling; otherwise held still.

>>> from iauv.vehicles.arm_kinematics import ArmKinematics, load_arm_config
>>> kin = ArmKinematics(load_arm_config())
>>> ctrl = ResolvedRateController(kin)
>>> q = np.array(kin.cfg.calibration_q_rad)
>>> qdot = ctrl.update(q, kin.fk(q)[:3, 3] + [0.0, 0.0, 0.05], dt_s=0.05)
>>> ctrl.reached, bool(np.linalg.norm(qdot) > 0)
(False, True)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array
from iauv.vehicles.arm_kinematics import N_JOINTS, ArmKinematics, ResolvedRateConfig

POSITION_JOINTS = 3   # joints 1-3 place the tool point; joint 4 turns about the forearm axis


def damped_pinv(J: Array, damping_max: float, threshold: float) -> Array:
    """Damped least-squares pseudo-inverse with variable damping, via the SVD ``J = U S V^T``::

        J^+ = V diag(s_i / (s_i^2 + lambda^2)) U^T  (= J^T (J J^T + lambda^2 I)^-1 for full row rank)

    ``lambda^2 = (1 - (s_min / threshold)^2) damping_max^2`` when the smallest singular value ``s_min``
    is below ``threshold``, else 0 (the plain pseudo-inverse).
    """
    m, n = J.shape
    if n == 0:
        return np.zeros((0, m))
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    s_min = float(s[-1])
    lam2 = (1.0 - (s_min / threshold) ** 2) * damping_max**2 if s_min < threshold else 0.0
    denom = s**2 + lam2
    inv_s = np.divide(s, denom, out=np.zeros_like(s), where=denom > 1e-300)
    return (Vt.T * inv_s) @ U.T


class ResolvedRateController:
    """Joint-velocity commands that drive the tool point to a waypoint (eq. 16); see the module docstring.

    ``update(q_estimated, target_position_base_m, dt_s, jaw_angle_rad=None) -> qdot`` (4,). After each
    update, ``reached`` says whether the waypoint (and the jaw angle, if one was given) is within
    tolerance, and ``position_error_m`` is the distance from the estimated tool point to the waypoint.
    """

    def __init__(self, kin: ArmKinematics, cfg: ResolvedRateConfig | None = None) -> None:
        self.kin = kin
        self.cfg = cfg or kin.cfg.resolved_rate
        arm = kin.cfg
        self.lower_rad = arm.lower_rad
        self.upper_rad = arm.upper_rad
        self.min_speed_radps = arm.min_speed_radps
        self.max_speed_radps = arm.max_speed_radps
        self.position_error_m = float("inf")
        self.jaw_error_rad = 0.0
        self.reached = False

    def update(self, q_estimated: ArrayLike, target_position_base_m: ArrayLike, dt_s: float, *,
               jaw_angle_rad: float | None = None) -> Array:
        q = np.asarray(q_estimated, dtype=float).reshape(N_JOINTS)
        target = np.asarray(target_position_base_m, dtype=float).reshape(3)
        if dt_s <= 0.0:
            raise ValueError("dt_s must be positive")
        qdot = np.zeros(N_JOINTS)

        e = target - self.kin.fk(q)[:3, 3]
        self.position_error_m = float(np.linalg.norm(e))
        position_reached = self.position_error_m <= self.cfg.waypoint_tolerance_m
        if not position_reached:
            qdot[:POSITION_JOINTS] = self._position_rates(q, e, dt_s)

        jaw_reached = True
        if jaw_angle_rad is not None:
            qdot[3], jaw_reached = self._jaw_rate(q[3], float(jaw_angle_rad), dt_s)
        else:
            self.jaw_error_rad = 0.0
        self.reached = position_reached and jaw_reached
        return qdot

    # ----------------------------------------------------------------------------------------------------

    def _blocked(self, q: Array, qdot: Array, i: int) -> bool:
        """Would ``qdot[i]`` drive joint i into (the margin of) one of its limits?"""
        m = self.cfg.limit_margin_rad
        return bool((qdot[i] < 0.0 and q[i] <= self.lower_rad[i] + m)
                    or (qdot[i] > 0.0 and q[i] >= self.upper_rad[i] - m))

    def _position_rates(self, q: Array, e: Array, dt_s: float) -> Array:
        J = self.kin.position_jacobian(q)[:, :POSITION_JOINTS]
        active = list(range(POSITION_JOINTS))
        dq = np.zeros(POSITION_JOINTS)          # joint displacement that removes the error: J^+ x_e
        for _ in range(POSITION_JOINTS + 1):
            dq = np.zeros(POSITION_JOINTS)
            dq[active] = damped_pinv(J[:, active], self.cfg.damping_max,
                                     self.cfg.singular_value_threshold) @ e   # eq. (16)
            blocked = [i for i in active if self._blocked(q, dq, i)]
            if not blocked:
                break
            active = [i for i in active if i not in blocked]
        dq[[i for i in range(POSITION_JOINTS) if i not in active]] = 0.0

        qdot = self.cfg.gain_per_s * dq
        vmax = self.max_speed_radps[:POSITION_JOINTS]
        vmin = self.min_speed_radps[:POSITION_JOINTS]
        over = np.abs(qdot) / vmax
        if np.max(over) > 1.0:                  # scale the whole vector: same Cartesian direction
            qdot = qdot / np.max(over)

        # The drivers' minimum speed: move at the minimum or not at all.
        step = vmin * dt_s
        slow = np.abs(qdot) < vmin
        qdot[slow & (np.abs(dq) >= 0.5 * step)] = (np.sign(dq) * vmin)[slow & (np.abs(dq) >= 0.5 * step)]
        qdot[slow & (np.abs(dq) < 0.5 * step)] = 0.0

        if not np.any(qdot):
            qdot = self._nudge(q, J, e, step)
        for i in range(POSITION_JOINTS):
            if self._blocked(q, qdot, i):
                qdot[i] = 0.0
        return qdot

    def _nudge(self, q: Array, J: Array, e: Array, step: Array) -> Array:
        """The one minimum-speed joint move that most reduces the predicted error, if any does."""
        best = float(np.linalg.norm(e))
        qdot = np.zeros(POSITION_JOINTS)
        choice: tuple[int, float] | None = None
        for i in range(POSITION_JOINTS):
            for sign in (1.0, -1.0):
                trial = np.zeros(POSITION_JOINTS)
                trial[i] = sign
                if self._blocked(q, trial, i):
                    continue
                err = float(np.linalg.norm(e - J[:, i] * sign * step[i]))
                if err < best - 1e-12:
                    best, choice = err, (i, sign)
        if choice is not None:
            qdot[choice[0]] = choice[1] * self.min_speed_radps[choice[0]]
        return qdot

    def _jaw_rate(self, q4: float, target_rad: float, dt_s: float) -> tuple[float, bool]:
        lo, hi = self.lower_rad[3], self.upper_rad[3]
        # The equivalent of the target inside the joint's range: the jaw cannot turn through its limits.
        t = lo + (target_rad - lo) % (2.0 * np.pi)
        t = min(t, hi)
        err = t - q4
        self.jaw_error_rad = float(err)
        if abs(err) <= self.cfg.jaw_tolerance_rad:
            return 0.0, True
        rate = self.cfg.jaw_gain_per_s * err
        vmin, vmax = self.min_speed_radps[3], self.max_speed_radps[3]
        rate = float(np.clip(rate, -vmax, vmax))
        if abs(rate) < vmin:
            rate = float(np.sign(err) * vmin) if abs(err) >= 0.5 * vmin * dt_s else 0.0
        return rate, False
