"""The arm service: joint-velocity, tool-point and joint-target requests with expiry, the arm's control
(eq. 16), the jaw, the encoders' initialisation, the visual-servo joint estimate and the camera-to-arm
calibration (paper secs. VI-VII, eqs. 12-16), over the arm's raw devices.

:class:`ArmService` is the behaviour side's ``vehicle.arm`` (:class:`iauv.vehicles.hal.Arm`):

- ``request_joint_velocities(qdot, requester)`` stores a request stamped with the current time; every
  physics step :meth:`ArmService.command` sends it to the drivers while it is younger than
  ``arm_request_expiry_s`` (``stack/stack.yaml``), then zeros once (an idle arm is not re-commanded);
- ``request_tool(target, requester, jaw_angle_rad)`` and ``request_joints(q, requester)`` store a target
  instead; at ``arm_control_rate_hz`` :meth:`ArmService.command` turns it into joint velocities on the
  joint estimate, with the resolved-rate law ``qdot = J_e^+ x_e`` (eq. 16,
  :class:`iauv.controllers.resolved_rate.ResolvedRateController`) or the joint-space law
  (:func:`iauv.controllers.joint_space.joint_rates`), and ``goal_status(requester)`` says whether it is
  reached. The latest request of any kind replaces the one before; all expire alike;
- ``config()`` is the arm's description; ``camera_calibration()`` the ``^bM_c`` in use and
  ``calibrate_camera(since_s)`` eq. (12) from the jaw-marker views since then (below);
- ``set_zero()`` asks the drivers to zero the relative hall encoders (the behaviour has driven every
  joint against its limit first) and forgets the visual-servo offsets;
- ``state().at_limits`` is the limit detection of the paper's arm, from the counts alone: a joint that the
  active request drives (beyond the drivers' dead-band) and whose counts have changed by less than
  ``limit_stall_tolerance_rad`` for ``limit_stall_s`` is against a mechanical limit (judged from the
  readings ``state()`` takes, so it needs two of them that far apart: a behaviour reads every tick);
- ``state()`` is the hall readings plus the visual-servo offsets (eq. 14) once initialised: every
  jaw-marker detection refreshes the offsets (eq. 13) through a
  :class:`iauv.estimators.visual_servo.VisualServoJointEstimator` whose camera-to-base transform ``^bM_c``
  comes from the layout (``inv(T_body_arm_base) T_body_stereo_left``) until ``calibrate_camera`` computes
  it from the jaw marker, eq. (12): ``^bM_c = ^bM_e (^cM_m ^mM_e)^-1`` for each view with its hall
  readings, averaged (positions by their mean, rotations by the rotation nearest their mean).

    arm = ArmService(devices, load_arm_config(), layout, load_stack_config())
    arm.request_joint_velocities([0.0, 0.1, 0.0, 0.0], requester="test")
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from iauv.controllers.joint_space import joint_rates
from iauv.controllers.resolved_rate import ResolvedRateController
from iauv.estimators.visual_servo import VisualServoJointEstimator, calibrate_T_base_camera
from iauv.geometry import Array, inv_T
from iauv.stack.config import StackConfig
from iauv.vehicles.arm_kinematics import ArmConfig, ArmKinematics
from iauv.vehicles.hal import ArmGoalStatus, ArmState, RawDevices
from iauv.vehicles.layout import LayoutConfig, T_body_arm_base, T_body_stereo

#: Jaw-marker views kept for the camera calibration (eq. 12): about 10 s at the stereo camera's 3 Hz.
MARKER_VIEWS_KEPT = 30


@dataclass
class ArmRequest:
    """A request: joint velocities (``kind`` "qdot"), a tool-point target ("tool") or a joint target
    ("joints"); for the last two ``qdot_radps`` is the control's latest output."""

    qdot_radps: Array
    requester: str
    stamp_s: float
    kind: str = "qdot"
    target: Array | None = None
    jaw_angle_rad: float | None = None


class ArmService:
    """The arm as behaviours see it, over the arm's raw devices (see the module docstring)."""

    def __init__(self, devices: RawDevices, arm_config: ArmConfig, layout: LayoutConfig,
                 config: StackConfig) -> None:
        self._devices = devices
        self.cfg = arm_config
        self.kin = ArmKinematics(arm_config)          # the nominal model, as the vehicle's software has
        T_body_base = T_body_arm_base(layout)
        self.T_base_camera = inv_T(T_body_base) @ T_body_stereo(layout, "left")   # ^bM_c (eq. 12)
        self.estimator = VisualServoJointEstimator(self.kin, self.T_base_camera, arm_config.T_marker_ee(),
                                                   max_jump_rad=config.servo_max_jump_rad)
        self.controller = ResolvedRateController(self.kin)                      # eq. 16
        self._joint_gain_per_s = config.arm_joint_gain_per_s
        self._joint_tolerance_rad = config.arm_joint_tolerance_rad
        self._control_period_s = 1.0 / config.arm_control_rate_hz
        self._next_control_s = -np.inf
        self._last_control_s: float | None = None
        self._expiry_s = config.arm_request_expiry_s
        self._stall_tolerance_rad = config.limit_stall_tolerance_rad
        self._stall_s = config.limit_stall_s
        self._request: ArmRequest | None = None
        self._commanded = False
        self.initialised = False
        self.servo_updates = 0
        n = len(arm_config.joints)
        self._deadband_radps = np.array([j.deadband_radps for j in arm_config.joints])
        self._still_hall: Array | None = None        # the counts since which each joint has not moved
        self._still_since_s = np.zeros(n)
        self._driven = np.zeros(n, dtype=bool)
        self.T_base_camera_calibrated: Array | None = None
        self._marker_views: deque[tuple[float, Array, Array]] = deque(maxlen=MARKER_VIEWS_KEPT)

    # -- the behaviour side (iauv.vehicles.hal.Arm)
    def state(self) -> ArmState:
        r = self._devices.read_joint_encoders()
        hall = np.asarray(r.hall_counts_rad, dtype=float)
        now_s = float(self._devices.now_s())
        return ArmState(t_s=now_s, joint_positions_rad=self.joint_estimate(hall),
                        hall_positions_rad=hall.copy(), initialised=self.initialised,
                        jaw_closed=self._devices.jaw_closed(), at_limits=self._at_limits(now_s, hall))

    def _at_limits(self, now_s: float, hall: Array) -> tuple[bool, ...]:
        """Per joint: driven by the active request, yet its counts stand still (see the module docstring)."""
        req = self._request
        active = req is not None and now_s - req.stamp_s <= self._expiry_s
        driven = (np.abs(req.qdot_radps) >= self._deadband_radps) if active and req is not None \
            else np.zeros(len(self._driven), dtype=bool)
        if self._still_hall is None:
            self._still_hall = hall.copy()
            self._still_since_s[:] = now_s
        moved = (np.abs(hall - self._still_hall) > self._stall_tolerance_rad) | (driven & ~self._driven)
        self._still_hall = np.where(moved, hall, self._still_hall)
        self._still_since_s = np.where(moved, now_s, self._still_since_s)
        self._driven = driven
        stalled = driven & (now_s - self._still_since_s >= self._stall_s - 1e-9)
        return tuple(bool(v) for v in stalled)

    def request_joint_velocities(self, qdot_radps: ArrayLike, requester: str) -> None:
        self._request = ArmRequest(np.asarray(qdot_radps, dtype=float).copy(), requester,
                                   self._devices.now_s())

    def request_tool(self, target_base_m: ArrayLike, requester: str,
                     jaw_angle_rad: float | None = None) -> None:
        self._goal("tool", np.asarray(target_base_m, dtype=float).reshape(3).copy(), requester, jaw_angle_rad)

    def request_joints(self, q_rad: ArrayLike, requester: str) -> None:
        self._goal("joints", np.asarray(q_rad, dtype=float).reshape(len(self.cfg.joints)).copy(), requester)

    def goal_status(self, requester: str) -> ArmGoalStatus | None:
        req = self._request
        if req is None or req.kind == "qdot" or req.requester != requester or req.target is None:
            return None
        q = self.joint_estimate(np.asarray(self._devices.read_joint_encoders().hall_counts_rad, dtype=float))
        if req.kind == "joints":
            reached = bool(np.all(np.abs(req.target - q) <= self._joint_tolerance_rad))
            return ArmGoalStatus(requester, "joints", reached, False, 0.0, 0.0)
        error_m = float(np.linalg.norm(req.target - self.kin.fk(q)[:3, 3]))
        jaw_error = 0.0 if req.jaw_angle_rad is None else float(req.jaw_angle_rad - q[3])
        rr = self.controller.cfg
        reached = error_m <= rr.waypoint_tolerance_m and abs(jaw_error) <= rr.jaw_tolerance_rad
        stalled = self._last_control_s is not None and not np.any(req.qdot_radps[:3])
        return ArmGoalStatus(requester, "tool", reached, bool(stalled), error_m, jaw_error)

    def set_jaw(self, closed: bool) -> None:
        self._devices.set_jaw(bool(closed))

    def config(self) -> ArmConfig:
        return self.cfg

    def camera_calibration(self) -> Array:
        calibrated = self.T_base_camera_calibrated
        return calibrated if calibrated is not None else self.T_base_camera

    def calibrate_camera(self, since_s: float) -> Array:
        """Eq. (12) from every jaw-marker view taken since ``since_s`` (the arm held still), averaged; the
        visual servoing then uses it (its offsets start afresh). RuntimeError without a view or before the
        encoders' initialisation."""
        if not self.initialised:
            raise RuntimeError("the arm has not been initialised")
        views = [(T_cm, hall) for t_s, T_cm, hall in self._marker_views if t_s >= since_s - 1e-9]
        if not views:
            raise RuntimeError(f"no jaw-marker view since {since_s:.1f} s")
        T_marker_ee = self.cfg.T_marker_ee()
        Ts = [calibrate_T_base_camera(T_cm, hall, self.kin, T_marker_ee) for T_cm, hall in views]
        U, _, Vt = np.linalg.svd(np.mean([T[:3, :3] for T in Ts], axis=0))
        T = np.eye(4)
        T[:3, :3] = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
        T[:3, 3] = np.mean([T[:3, 3] for T in Ts], axis=0)
        self.T_base_camera_calibrated = T
        self.estimator.T_base_camera = T
        self.estimator.reset()
        return T

    def set_zero(self) -> None:
        self._devices.zero_joint_encoders()
        self.estimator.reset()
        self.initialised = True

    # -- the stack's side
    @property
    def request(self) -> ArmRequest | None:
        """The last joint-velocity request (active or expired), None after a stop."""
        return self._request

    def joint_estimate(self, hall_rad: Array) -> Array:
        """The joints from hall readings: plus the visual-servo offsets (eq. 14) once initialised."""
        return self.estimator.joints(hall_rad) if self.initialised else hall_rad.copy()

    def _goal(self, kind: str, target: Array, requester: str, jaw_angle_rad: float | None = None) -> None:
        req = self._request
        now_s = self._devices.now_s()
        same = (req is not None and req.kind == kind and req.requester == requester and req.target is not None
                and np.array_equal(req.target, target) and req.jaw_angle_rad == jaw_angle_rad)
        if same:
            req.stamp_s = now_s                              # renewed
            return
        self._request = ArmRequest(np.zeros(len(self.cfg.joints)), requester, now_s, kind, target,
                                   jaw_angle_rad)
        self._next_control_s = -np.inf                       # a new target: control at the next step
        self._last_control_s = None

    def _control(self, req: ArmRequest, t_s: float) -> None:
        """One control update of a tool or joint request on the joint estimate."""
        q = self.joint_estimate(np.asarray(self._devices.read_joint_encoders().hall_counts_rad, dtype=float))
        dt_s = self._control_period_s if self._last_control_s is None else max(t_s - self._last_control_s,
                                                                                1e-6)
        assert req.target is not None
        if req.kind == "tool":
            req.qdot_radps = self.controller.update(q, req.target, dt_s, jaw_angle_rad=req.jaw_angle_rad)
        else:
            req.qdot_radps, _ = joint_rates(q, req.target, dt_s, self._joint_gain_per_s,
                                            self._joint_tolerance_rad, self.cfg)
        self._last_control_s = t_s

    def command(self, t_s: float) -> None:
        """Send the active request to the drivers (every physics step), or zeros once when it expired; a
        tool or joint request is first turned into joint velocities when its control update is due."""
        req = self._request
        active = req is not None and t_s - req.stamp_s <= self._expiry_s
        if active and req is not None and req.kind != "qdot" and t_s + 1e-9 >= self._next_control_s:
            self._next_control_s = max(self._next_control_s, t_s) + self._control_period_s
            self._control(req, t_s)
        if active or self._commanded:
            self._devices.set_joint_velocities(req.qdot_radps if active and req is not None
                                               else np.zeros(len(self.cfg.joints)))
            self._commanded = active

    def stop(self) -> None:
        """Forget the request (the arm stops at the next step)."""
        self._request = None

    def servo_update(self, T_camera_marker: Array, t_s: float) -> None:
        """A jaw-marker detection: refresh the visual-servo offsets (eq. 13), once initialised."""
        if not self.initialised:
            return
        hall = np.asarray(self._devices.read_joint_encoders().hall_counts_rad, dtype=float)
        self._marker_views.append((float(t_s), np.asarray(T_camera_marker, dtype=float), hall))
        if self.estimator.update(T_camera_marker, hall, t_s):
            self.servo_updates += 1
