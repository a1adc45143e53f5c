"""The Girona 500's low-level controller: a per-DoF cascade pose -> twist -> wrench -> thrusters.

Palomeras et al., "I-AUV Docking and Intervention in a Subsea Panel", IROS 2014, Sec. IV and Fig. 3:
a requested pose is turned into a twist, the twist into a wrench and the wrench into thruster setpoints,
and each DoF is treated independently, so a behaviour may ask for a pose on ``z`` and ``yaw``, a velocity on
``u`` and a wrench on another DoF at the same time.

One :meth:`CascadeController.update` does, per controlled DoF (``x/u``, ``y/v``, ``z/w``, ``yaw/r``):

1. **Merge** the active requests (:mod:`controllers.merge`): each DoF gets a mode, pose, twist or wrench,
   or nothing.
2. **Pose loop** (POSE DoFs). A PID per world axis maps the position error (NED) to a world velocity,
   with the measured world velocity as the derivative; the yaw error is wrapped to [-pi, pi) and its PID
   gives a yaw rate. The world velocity is rotated into the body frame, ``nu = R^T v``, the body axes that
   are not in POSE mode are dropped, and the result is scaled down as a whole (keeping its direction, so
   the vehicle heads straight for the goal) until every axis is within the velocity limits. A twist
   requested at the same priority is added as a feed-forward.
3. **Velocity loop** (POSE and TWIST DoFs). A PID per body axis on the velocity error, plus a
   feed-forward of the vehicle's damping at the setpoint, ``D_lin * nu' + D_quad * nu' |nu'|``, plus any
   wrench requested at the same priority; limited to the wrench limits. A *requested* twist (TWIST mode)
   first goes through a first-order reference model (time constant ``twist_reference_time_constant_s``)
   whose acceleration is fed forward through the rigid-body plus added mass: a step in the requested
   speed then needs little from the integrator, which would otherwise wind up during the rise and
   overshoot. (The pose loop's output is smooth already and is used as it is.)
4. **Wrench** (WRENCH DoFs): the requested force or moment, limited. DoFs with no request get zero.
5. **Allocation** (:mod:`controllers.allocation`): wrench -> thruster setpoints.

Requests expire: ``now_s - stamp_s > expiry_s`` drops a request, and the controller also never keeps one
longer than ``max_request_age_s`` from ``gains.yaml``, so a silent executive leaves the vehicle with zero
thrust. A request from the same requester and of the same kind replaces the previous one (a renewal).

Loop state: a DoF's pose integrator is reset when the DoF leaves POSE mode, and its velocity integrator
when the velocity loop stops being used (the DoF goes to WRENCH or idle). Switching between POSE and TWIST
keeps the velocity integrator, so what it had learnt (a current, say) carries over without a bump. A gap
between updates longer than ``max_update_interval_s`` resets every loop; the first update after that (and
the very first one) integrates over the nominal ``control_period_s``.

Roll and pitch are passive on the Girona 500 (righting moment from its buoyancy and weight); roll is not
controlled (requests on it are ignored, its wrench is zero). Pitch has the heave pair's moment, bow against
stern, limited to ``max_wrench.m_nm``, and two uses of it: a *wrench* request on pitch goes to the
allocation as it is, and a *pose* request on pitch turns on the **pitch hold**, one PID from the pitch
error straight to the moment (``pitch_hold`` in ``gains.yaml``; the measured pitch rate ``q`` as its
derivative, a wrench requested on pitch as its feed-forward): the push holds the vehicle level against the
seats' push-back above the thrust line (``behaviours/docking.py`` ``Push``). Twist requests on pitch are
ignored. Simplifications: the pose loop
takes the yaw rate ``r`` as the rate of the yaw angle, true for small roll and pitch. A pose requested on
only one of ``x`` and ``y`` acts through the body axis of the same index only, so when the vehicle is not
aligned with the world axes part of that correction is dropped; poses on ``x`` and ``y`` go together in
practice (homing).

>>> from iauv.vehicles.hal import MotionRequest, NavigationEstimate, RequestKind, axes_mask
>>> ctl = CascadeController()
>>> ctl.request(MotionRequest(RequestKind.POSE, (0, 0, 5.0, 0, 0, 0), axes_mask("z"), "depth", stamp_s=0.0))
>>> u = ctl.update(0.0, [0, 0, 4.0], [0, 0, 0], [0, 0, 0], [0, 0, 0])
>>> bool(ctl.last_wrench_n[2] > 0)     # 1 m above the goal (NED): push down
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from iauv.controllers.allocation import ThrusterAllocator
from iauv.controllers.config import ControllerGains, PidGains, load_gains
from iauv.controllers.merge import (
    ControlMode,
    MergedCommand,
    RequestConflictError,
    check_request,
    find_conflicts,
    merge_requests,
)
from iauv.controllers.pid import PID
from iauv.geometry import Array, rotation_rows, wrap_angle
from iauv.vehicles.hal import MotionRequest, NavigationEstimate, RequestKind
from iauv.vehicles.params import VehicleParams, load_vehicle_params

CONTROLLED_DOFS = (0, 1, 2, 5)     # x/u, y/v, z/w, yaw/r; roll and pitch are passive
PITCH = 4                          # ... but takes a requested moment or the pitch hold (module docstring)
LINEAR_DOFS = (0, 1, 2)


def _clip(value: float, limit: float) -> float:
    """``value`` limited to ``[-limit, limit]`` (both floats)."""
    return limit if value > limit else (-limit if value < -limit else value)


Rows = list[list[float]]     # a rotation matrix's rows (iauv.geometry.rotation_rows)


def _rotate(R: Rows, x: float, y: float, z: float) -> list[float]:
    """R @ (x, y, z)."""
    return [r[0] * x + r[1] * y + r[2] * z for r in R]


def _rotate_back(R: Rows, x: float, y: float, z: float) -> list[float]:
    """R^T @ (x, y, z)."""
    r0, r1, r2 = R
    return [r0[i] * x + r1[i] * y + r2[i] * z for i in range(3)]


def _floats(values: ArrayLike, n: int) -> list[float]:
    """``n`` values as Python floats: the per-DoF loops below do scalar work, which is several times
    cheaper on floats than on numpy scalars."""
    if type(values) is np.ndarray and values.dtype == np.float64 and values.shape == (n,):
        return values.tolist()
    return np.asarray(values, dtype=float).reshape(n).tolist()


def _pid(g: PidGains, limit: float) -> PID:
    return PID(g.kp, g.ki, g.kd, output_limit=limit, integral_limit=g.integral_limit)


class CascadeController:
    """Per-DoF cascade controller of one vehicle (module docstring for the loops and rules)."""

    def __init__(self, gains: ControllerGains | None = None, params: VehicleParams | None = None) -> None:
        self.gains = gains if gains is not None else load_gains()
        self.params = params if params is not None else load_vehicle_params()
        self.allocator = ThrusterAllocator(self.params)
        self.max_velocity = self.gains.max_velocity.as_body_vector()
        self.max_wrench = self.gains.max_wrench.as_body_vector()
        self.linear_damping = np.asarray(self.params.linear_damping, dtype=float)
        self.quadratic_damping = np.asarray(self.params.quadratic_damping, dtype=float)
        added = np.asarray(self.params.added_mass, dtype=float)
        inertia = np.asarray(self.params.inertia_kgm2, dtype=float)
        self.mass = np.concatenate([self.params.mass_kg + added[:3], inertia + added[3:]])
        # The same constants as floats for the per-DoF loops.
        self._max_velocity: list[float] = self.max_velocity.tolist()
        self._max_wrench: list[float] = self.max_wrench.tolist()
        self._linear_damping: list[float] = self.linear_damping.tolist()
        self._quadratic_damping: list[float] = self.quadratic_damping.tolist()
        self._mass: list[float] = self.mass.tolist()
        # The linear pose PIDs are not clamped one by one: their outputs are scaled together to the velocity
        # limits in the body frame (keeping the direction of travel), and told what was applied.
        pose_limits = {0: math.inf, 1: math.inf, 2: math.inf, 5: float(self.max_velocity[5])}
        self._pose_pid = {d: _pid(g, pose_limits[d]) for d, g in self.gains.pose.by_dof().items()}
        self._vel_pid = {d: _pid(g, float(self.max_wrench[d]))
                         for d, g in self.gains.velocity.by_dof().items()}
        self._pitch_pid = _pid(self.gains.pitch_hold.pitch, float(self.max_wrench[PITCH]))
        self._requests: dict[tuple[str, RequestKind], MotionRequest] = {}
        self._modes: list[ControlMode | None] = [None] * 6
        self._last_t: float | None = None
        self._twist_ref = [math.nan] * 6       # reference-model state of requested twists
        # The last merge and what it was made from: requests renewed with the same content (the usual case,
        # a behaviour renewing its request every tick) merge to the same command, so it is reused.
        self._merge_key: tuple | None = None
        self._merged: MergedCommand | None = None
        # (merged command, its modes, idle, whether the pose loop has a DoF: x, y, z or yaw in POSE)
        self._modes_of: tuple = (None, None, True, False)
        # Diagnostics of the last update.
        self.last_command: MergedCommand | None = None
        self.last_twist_setpoint: Array = np.full(6, np.nan)   # body twist setpoint; NaN where unused
        self.last_wrench_n: Array = np.zeros(6)                # body wrench sent to the allocation
        self.last_setpoints: Array = np.zeros(self.allocator.n_thrusters)

    # ---- requests ---------------------------------------------------------------------------------

    def _expired(self, req: MotionRequest, now_s: float) -> bool:
        return now_s - req.stamp_s > min(req.expiry_s, self.gains.max_request_age_s)

    def _prune(self, now_s: float) -> None:
        requests = self._requests
        for r in requests.values():
            if self._expired(r, now_s):
                break
        else:
            return                  # the usual case: nothing expired, nothing to rebuild
        for key in [k for k, r in requests.items() if self._expired(r, now_s)]:
            del requests[key]

    def request(self, req: MotionRequest) -> None:
        """Send or renew a request (keyed by requester and kind); it expires after ``req.expiry_s``.

        Raises :class:`controllers.merge.RequestConflictError` (and keeps the previous requests) when the
        request asks for a pose on a DoF where another request of the same priority asks for a different
        one, and ``ValueError`` when it is malformed.
        """
        check_request(req)
        self._prune(req.stamp_s)
        key = (req.requester, req.kind)
        others = [r for k, r in self._requests.items() if k != key]
        if others:                  # (a request alone cannot conflict)
            conflicts = find_conflicts(others + [req], pose_tolerance=self.gains.pose_conflict_tolerance)
            if conflicts:
                raise RequestConflictError("; ".join(conflicts))
        self._requests[key] = req

    def cancel(self, requester: str) -> None:
        """Drop every request from ``requester`` at once."""
        for key in [k for k in self._requests if k[0] == requester]:
            del self._requests[key]

    def active_requests(self, now_s: float | None = None) -> list[MotionRequest]:
        """Requests still in force at ``now_s`` (default: the time of the last update)."""
        t = self._last_t if now_s is None else now_s
        if t is None:
            return list(self._requests.values())
        return [r for r in self._requests.values() if not self._expired(r, t)]

    # ---- control ----------------------------------------------------------------------------------

    def reset(self) -> None:
        """Forget every loop's state (the requests are kept)."""
        for pid in (*self._pose_pid.values(), *self._vel_pid.values(), self._pitch_pid):
            pid.reset()
        self._modes = [None] * 6
        self._last_t = None
        self._twist_ref = [math.nan] * 6
        self.last_twist_setpoint = np.full(6, np.nan)

    @property
    def modes(self) -> list[ControlMode | None]:
        """The mode of each DoF ``[x, y, z, roll, pitch, yaw]`` in the last update."""
        return list(self._modes)

    def _switch_modes(self, new: list[ControlMode | None]) -> None:
        uses_velocity = (ControlMode.POSE, ControlMode.TWIST)
        for d in CONTROLLED_DOFS:
            old = self._modes[d]
            if old is ControlMode.POSE and new[d] is not ControlMode.POSE:
                self._pose_pid[d].reset()
            if old in uses_velocity and new[d] not in uses_velocity:
                self._vel_pid[d].reset()
        if self._modes[PITCH] is ControlMode.POSE and new[PITCH] is not ControlMode.POSE:
            self._pitch_pid.reset()
        self._modes = new

    def _shape_twist(self, d: int, target: float, measured: float, dt: float) -> tuple[float, float]:
        """First-order reference model of a requested twist: the setpoint for this step and the
        acceleration it asks for over the next step (fed forward through the mass)."""
        ref = self._twist_ref[d]
        if not math.isfinite(ref):
            last = float(self.last_twist_setpoint[d])
            if math.isfinite(last):
                ref = last          # from the pose loop: continue from its setpoint, no bump
            else:
                # From idle or wrench: start from the measured velocity when speeding up (that is what
                # the shaping is for), but take a request to slow down at once: the point of the segment
                # [0, measured] nearest the target.
                ref = min(max(target, min(0.0, measured)), max(0.0, measured))
        alpha = 1.0 - math.exp(-dt / self.gains.twist_reference_time_constant_s) if dt > 0 else 0.0
        nxt = ref + (target - ref) * alpha
        self._twist_ref[d] = nxt
        return ref, (nxt - ref) / dt if dt > 0 else 0.0

    def update(self, now_s: float, position_m: ArrayLike, rpy_rad: ArrayLike, velocity_mps: ArrayLike,
               angular_velocity_radps: ArrayLike) -> Array:
        """One control step from the navigation estimate; returns one setpoint per thruster in [-1, 1].

        ``position_m`` is NED, ``rpy_rad`` roll-pitch-yaw, ``velocity_mps`` and ``angular_velocity_radps``
        are body-frame ``[u, v, w]`` and ``[p, q, r]``.
        """
        if self._last_t is None or now_s - self._last_t > self.gains.max_update_interval_s:
            if self._last_t is not None:
                self.reset()
            dt = self.gains.control_period_s      # first step (or after a gap): the nominal period
        else:
            dt = max(0.0, now_s - self._last_t)
        self._last_t = now_s

        eta_pos = _floats(position_m, 3)
        rpy = _floats(rpy_rad, 3)
        nu = _floats(velocity_mps, 3) + _floats(angular_velocity_radps, 3)

        self._prune(now_s)
        command = self._merge(now_s)
        if command is not self._modes_of[0]:
            modes = command.modes()
            modes[3] = None                   # roll is passive; pitch takes a pose (the hold) or a wrench
            if modes[PITCH] is ControlMode.TWIST:
                modes[PITCH] = None
            pose_loop = any(modes[d] is ControlMode.POSE for d in CONTROLLED_DOFS)
            self._modes_of = (command, modes, command.idle(), pose_loop)
        # The same command as last time (a renewed request): its modes are the list already in force,
        # and switching to them changes nothing (read-only from here on).
        _, modes, idle, pose_loop = self._modes_of
        if modes is not self._modes:
            self._switch_modes(modes)
        self.last_command = command

        twist_sp = [math.nan] * 6
        accel = [0.0] * 6                  # reference-model acceleration (TWIST DoFs)
        tau = [0.0] * 6
        if pose_loop:                      # (a pose on pitch alone is the pitch hold's, below)
            self._pose_loop(command, modes, eta_pos, rpy, nu, dt, twist_sp)
        for d in CONTROLLED_DOFS:
            cmd = command.dofs[d]
            if cmd is None:
                continue
            if modes[d] is ControlMode.TWIST:
                target = _clip(cmd.twist, self._max_velocity[d])
                twist_sp[d], accel[d] = self._shape_twist(d, target, nu[d], dt)
            if modes[d] is ControlMode.WRENCH:
                tau[d] = _clip(cmd.wrench, self._max_wrench[d])
                continue
            # Velocity loop with damping and requested-wrench feed-forward (POSE and TWIST DoFs).
            sp = twist_sp[d]
            ff = self._linear_damping[d] * sp + self._quadratic_damping[d] * sp * abs(sp) + cmd.wrench
            ff += self._mass[d] * accel[d]
            tau[d] = self._vel_pid[d].update(sp - nu[d], nu[d], dt, feed_forward=ff)

        if modes[PITCH] is ControlMode.WRENCH:
            tau[PITCH] = _clip(command.dofs[PITCH].wrench, self._max_wrench[PITCH])
        elif modes[PITCH] is ControlMode.POSE:
            pitch = command.dofs[PITCH]
            tau[PITCH] = self._pitch_pid.update(pitch.pose - rpy[1], rpy[1], dt, measurement_rate=nu[4],
                                                feed_forward=pitch.wrench)
        for d in CONTROLLED_DOFS:
            if modes[d] is not ControlMode.TWIST:
                self._twist_ref[d] = math.nan
        self.last_twist_setpoint = np.array(twist_sp)
        self.last_wrench_n = np.array(tau)
        if idle or not any(tau):
            self.last_setpoints = np.zeros(self.allocator.n_thrusters)
        else:
            self.last_setpoints = self.allocator.allocate(tau)
        return self.last_setpoints.copy()

    def _merge(self, now_s: float) -> MergedCommand:
        """:func:`controllers.merge.merge_requests` of the requests in force (pruned just before), reused
        while they ask for the same thing: the merged command depends on each request's requester, kind,
        priority, values and mask, not on its stamp."""
        requests = list(self._requests.values())
        key = tuple((r.requester, r.kind, r.priority, r.values, r.disable_axis) for r in requests)
        if key != self._merge_key or self._merged is None:
            self._merged = merge_requests(requests, now_s, pose_tolerance=self.gains.pose_conflict_tolerance)
            self._merge_key = key
        return self._merged

    def update_from_estimate(self, nav: NavigationEstimate) -> Array:
        """:meth:`update` from a navigation estimate, at the estimate's time."""
        return self.update(nav.t_s, nav.position_m, nav.rpy_rad, nav.velocity_mps, nav.angular_velocity_radps)

    def _pose_loop(self, command: MergedCommand, modes: Sequence[ControlMode | None], eta_pos: list[float],
                   rpy: list[float], nu: list[float], dt: float, twist_sp: list[float]) -> None:
        R = rotation_rows(*rpy)
        v_world = _rotate(R, nu[0], nu[1], nu[2])
        v_world_sp = [0.0, 0.0, 0.0]
        for d in LINEAR_DOFS:
            if modes[d] is ControlMode.POSE:
                goal = command.dofs[d].pose
                v_world_sp[d] = self._pose_pid[d].update(goal - eta_pos[d], eta_pos[d], dt,
                                                         measurement_rate=v_world[d])
        # Body twist from the world velocity, only on the body axes in POSE mode.
        in_pose = [modes[d] is ControlMode.POSE for d in LINEAR_DOFS]
        body = [b if on else 0.0 for b, on in zip(_rotate_back(R, *v_world_sp), in_pose, strict=True)]
        limits = self._max_velocity[:3]
        ratio = max(abs(body[0]) / limits[0], abs(body[1]) / limits[1], abs(body[2]) / limits[2])
        if ratio > 1.0:
            body = [b / ratio for b in body]    # keep the direction of travel
        for d in LINEAR_DOFS:
            if in_pose[d]:
                twist_sp[d] = _clip(body[d] + command.dofs[d].twist, limits[d])
        # Anti-windup across the rotation and the scaling: what each world axis actually got.
        applied_world = _rotate(R, body[0], body[1], body[2])
        for d in LINEAR_DOFS:
            if modes[d] is ControlMode.POSE:
                self._pose_pid[d].limit_output(applied_world[d])
        if modes[5] is ControlMode.POSE:
            roll, pitch, yaw = rpy
            yaw_rate = (nu[4] * math.sin(roll) + nu[5] * math.cos(roll)) / max(math.cos(pitch), 1e-3)
            e = float(wrap_angle(command.dofs[5].pose - yaw))
            r_sp = self._pose_pid[5].update(e, yaw, dt, measurement_rate=yaw_rate)
            twist_sp[5] = _clip(r_sp + command.dofs[5].twist, self._max_velocity[5])
