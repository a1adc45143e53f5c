"""The docking behaviours (Palomeras et al., IROS 2014, sec. IV).

The docking manoeuvre has four steps: i) detect and map the panel with the EKF-SLAM; ii) approach a
waypoint 2 m in front of it (eqs. 5-6); iii) home to the docking waypoint, where the probes are nearly
inside the funnels, with pose control on [x, y, z, yaw]; iv) push forward (X = 35 N on the wrench
controller, w = 0 and yaw rate = 0 on the velocity controller) until the probes are seated; this project's
push also asks for pitch 0, which the vehicle's controller holds with the heave pair (``hold_level``: the
probes sit above the thrust line, and a vehicle free in pitch would pitch bow up about its lower probes,
docs/stub.md "Roll and pitch"). If the panel is not detected during homing, homing is aborted and the
vehicle goes back to the approach waypoint: in a mission file that is a ``guard`` on
``detection.panel.age_s`` around ``home`` inside a ``retry`` (see ``missions/dock.yaml``).

===========================  ==========================================================================
``map_panel``                holds station until the panel is mapped with a small enough covariance;
                             FAILURE ``PANEL_NOT_FOUND`` after ``timeout_s``
``go_to_approach_waypoint``  eqs. (5)-(6) to the waypoint ``standoff_m`` in front of the mapped panel;
                             SUCCESS within ``tolerance_m``; FAILURE ``NOT_MAPPED``
``face_panel``               holds the approach waypoint facing the panel until it is seen again
``home``                     pose request [x, y, z, yaw] on the docking waypoint; SUCCESS when held
                             within tolerance for ``settle_s``
``push``                     X = ``force_n``, w = 0, r = 0, pitch 0; SUCCESS when seated for
                             ``seated_hold_s``; FAILURE ``NOT_SEATED`` after ``timeout_s``
``hold_docked``              keeps pushing (the panel has no latch); RUNNING while docked, FAILURE
                             ``PUSHED_OUT`` when the probes leave the funnels for ``grace_s``
``undock``                   stops pushing and backs away ``distance_m``; SUCCESS when clear
``back_away``                backs away ``distance_m`` holding depth and heading (e.g. for a wider view)
``move_away``                pose request to a position relative to the panel, given or drawn from
                             the run's Generator; SUCCESS within tolerance
===========================  ==========================================================================

Waypoints are computed from the filter's landmark estimate (the mapped panel), never from the simulator's
truth, and "seated" is the vehicle's own estimate (``vehicle.docked()``). The run summary's homing error
is measured against the true geometry by an observer of the tooling
(:class:`iauv.tools.observers.HomingErrorObserver`), for analysis only.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from iauv.behaviours.base import IauvBehaviour
from iauv.behaviours.record import Docking
from iauv.controllers.approach import approach_command
from iauv.controllers.config import ApproachParams, load_gains
from iauv.geometry import Array, wrap_angle
from iauv.vehicles.hal import DetectionKind, MotionRequest, Priority, RequestKind, axes_mask
from iauv.vehicles.layout import load_layout

_LAYOUT = load_layout()
_APPROACH = load_gains().approach
#: Requests are renewed on every tick (10 Hz); they expire after three control periods (cola2).
REQUEST_EXPIRY_S = 0.3


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def panel_waypoint(landmark_position_m: Array, landmark_yaw_rad: float, x_in_panel_m: float) -> Array:
    """A point on the panel's axis, ``x_in_panel_m`` along P x (negative: in front of the panel)."""
    c, s = math.cos(landmark_yaw_rad), math.sin(landmark_yaw_rad)
    return np.asarray(landmark_position_m, dtype=float) + np.array([c * x_in_panel_m, s * x_in_panel_m, 0.0])


class VehicleBehaviour(IauvBehaviour):
    """Shared plumbing of the behaviours that move the vehicle: motion requests under the node's name,
    renewed every tick and cancelled when the node ends."""

    priority: int = Priority.NORMAL

    def send(self, kind: RequestKind, values: dict[str, float]) -> None:
        """Request ``values`` (DoF name -> value) on the named DoFs only; the others stay free."""
        full = [0.0] * 6
        for i, dof in enumerate(("x", "y", "z", "roll", "pitch", "yaw")):
            if dof in values:
                full[i] = float(values[dof])
        self.vehicle.motion.request(MotionRequest(
            kind=kind, values=tuple(full), disable_axis=axes_mask(*values),  # type: ignore[arg-type]
            requester=self.name, priority=self.priority, stamp_s=self.now_s(), expiry_s=REQUEST_EXPIRY_S))

    def terminate(self, new_status: Status) -> None:
        if self.context.vehicle is not None:
            self.vehicle.motion.cancel(self.name)

    def landmark(self) -> tuple[Array, float] | None:
        lm = self.vehicle.navigation.estimate().landmark
        if lm is None:
            return None
        return np.asarray(lm.position_m, dtype=float), float(lm.rpy_rad[2])

    # -- the run summary's docking entry --------------------------------------------------------------

    def open_docking(self) -> Docking:
        report = self.context.report
        if report.dockings and report.dockings[-1].end_s is None:
            docking = report.dockings[-1]
        else:
            docking = report.start_docking(self.now_s(), attempts=self.attempt())
        docking.attempts = self.attempt()
        return docking


class MapPanel(VehicleBehaviour):
    """Step i: hold station with the front camera on until the EKF-SLAM has mapped the panel."""

    class Params(_Params):
        max_position_std_m: float = Field(default=0.05, gt=0,
                                          description="Std of the panel position relative to the "
                                                      "vehicle (each axis, m) to accept the map.")
        timeout_s: float = Field(default=60.0, gt=0, description="Give up after this long (s).")

    def initialise(self) -> None:
        self.vehicle.perception.enable(DetectionKind.PANEL, True)
        est = self.vehicle.navigation.estimate()
        self._hold = {"x": est.position_m[0], "y": est.position_m[1], "z": est.position_m[2],
                      "yaw": est.yaw_rad}
        self._deadline_s = self.now_s() + self.params.timeout_s

    def update(self) -> Status:
        lm = self.vehicle.navigation.estimate().landmark
        if lm is not None:
            cov = lm.relative_position_covariance
            std = np.sqrt(np.diag(lm.covariance if cov is None else cov)[:3])
            if float(std.max()) <= self.params.max_position_std_m:
                self.feedback_message = f"mapped (std {std.max() * 100:.1f} cm)"
                return Status.SUCCESS
        if self.now_s() >= self._deadline_s:
            return self.fail("PANEL_NOT_FOUND",
                             f"the panel was not mapped within {self.params.timeout_s:g} s")
        self.send(RequestKind.POSE, self._hold)
        self.feedback_message = "looking for the panel"
        return Status.RUNNING


class GoToApproachWaypoint(VehicleBehaviour):
    """Step ii: the approach laws of eqs. (5)-(6) towards the waypoint in front of the mapped panel.

    The heading to the waypoint (eq. 5) and the waypoint's depth go to the pose controller; the surge of
    eq. (6), gated by the heading error, to the velocity controller.
    """

    class Params(_Params):
        standoff_m: float = Field(default=-_LAYOUT.approach_waypoint_x_m, gt=0,
                                  description="Distance of the waypoint in front of the panel (m).")
        tolerance_m: float = Field(default=_APPROACH.waypoint_tolerance_m, gt=0,
                                   description="Euclidean distance at which the waypoint is reached (m).")
        angle_error_rad: float = Field(default=_APPROACH.angle_error_rad, gt=0,
                                       description="Heading error above which surge is zero (rad), eq. (6).")
        approach_factor: float = Field(default=_APPROACH.approach_factor, gt=0,
                                       description="Distance over which surge ramps down (m), eq. (6).")
        max_surge_mps: float = Field(default=_APPROACH.max_surge_mps, gt=0,
                                     description="Surge far from the waypoint (m/s), eq. (6).")

    def initialise(self) -> None:
        self.vehicle.perception.enable(DetectionKind.PANEL, True)
        self.open_docking()
        p = self.params
        self._laws = ApproachParams(angle_error_rad=p.angle_error_rad, approach_factor=p.approach_factor,
                                    max_surge_mps=p.max_surge_mps, waypoint_tolerance_m=p.tolerance_m)

    def update(self) -> Status:
        lm = self.landmark()
        if lm is None:
            return self.fail("NOT_MAPPED", "the panel is not mapped: run map_panel first")
        waypoint = panel_waypoint(lm[0], lm[1], -self.params.standoff_m)
        est = self.vehicle.navigation.estimate()
        distance_m = float(np.linalg.norm(waypoint - est.position_m))
        if distance_m < self.params.tolerance_m:
            self.feedback_message = f"reached ({distance_m:.2f} m)"
            return Status.SUCCESS
        cmd = approach_command(est.position_m, est.yaw_rad, waypoint, self._laws)
        self.send(RequestKind.POSE, {"z": cmd.depth_m, "yaw": cmd.desired_yaw_rad})
        self.send(RequestKind.TWIST, {"x": cmd.surge_mps})
        self.feedback_message = f"{distance_m:.2f} m to go, surge {cmd.surge_mps:.2f} m/s"
        return Status.RUNNING


class FacePanel(VehicleBehaviour):
    """Between approach and homing: hold the approach waypoint and turn to the panel's heading until the
    front camera sees the panel again (the approach heads for the waypoint, not the panel, so the panel can
    leave the field of view on the way). FAILURE ``PANEL_LOST`` if it is not seen within ``timeout_s``."""

    class Params(_Params):
        standoff_m: float = Field(default=-_LAYOUT.approach_waypoint_x_m, gt=0,
                                  description="Distance of the held waypoint in front of the panel (m).")
        yaw_tolerance_rad: float = Field(default=0.05, gt=0, description="Heading tolerance (rad).")
        fresh_s: float = Field(default=0.5, gt=0, description="A detection at most this old counts (s).")
        timeout_s: float = Field(default=30.0, gt=0, description="Give up after this long (s).")

    def initialise(self) -> None:
        self.vehicle.perception.enable(DetectionKind.PANEL, True)
        self._start_s = self.now_s()

    def update(self) -> Status:
        lm = self.landmark()
        if lm is None:
            return self.fail("NOT_MAPPED", "the panel is not mapped: run map_panel first")
        position, yaw = lm
        hold = panel_waypoint(position, yaw, -self.params.standoff_m)
        self.send(RequestKind.POSE, {"x": hold[0], "y": hold[1], "z": hold[2], "yaw": yaw})
        est = self.vehicle.navigation.estimate()
        yaw_error = abs(wrap_angle(yaw - est.yaw_rad))
        det = self.vehicle.perception.latest(DetectionKind.PANEL)
        seen = det is not None and self.now_s() - det.t_s <= self.params.fresh_s
        if seen and yaw_error <= self.params.yaw_tolerance_rad:
            return Status.SUCCESS
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("PANEL_LOST", "the panel is not in view after turning towards it")
        self.feedback_message = f"turning, {math.degrees(yaw_error):.1f} deg to go"
        return Status.RUNNING


class Home(VehicleBehaviour):
    """Step iii: pose control on [x, y, z, yaw] to the docking waypoint (probes nearly in the funnels).

    Homing is done when the error, averaged over the last ``settle_s``, is within tolerance on every axis
    and no sample of the window strays beyond twice the tolerance. Averaging matters for yaw: the heading
    comes straight from the AHRS (0.5 deg noise), so an instantaneous test would wait for a lucky reading.
    """

    class Params(_Params):
        standoff_m: float = Field(default=-_LAYOUT.docking_waypoint_x_m, gt=0,
                                  description="Body origin's distance in front of the panel face (m).")
        tolerance_m: float = Field(default=0.01, gt=0,
                                   description="Tolerance on the window's mean error, each axis (m).")
        yaw_tolerance_rad: float = Field(default=0.005, gt=0,
                                         description="Yaw tolerance on the window's mean error (rad).")
        settle_s: float = Field(default=2.0, gt=0, description="Length of the averaging window (s).")

    def initialise(self) -> None:
        self.vehicle.perception.enable(DetectionKind.PANEL, True)
        self._window: deque[tuple[float, Array]] = deque()
        self.open_docking()

    def update(self) -> Status:
        lm = self.landmark()
        if lm is None:
            return self.fail("NOT_MAPPED", "the panel is not mapped: run map_panel first")
        position, yaw = lm
        target = panel_waypoint(position, yaw, -self.params.standoff_m)
        self.send(RequestKind.POSE, {"x": target[0], "y": target[1], "z": target[2], "yaw": yaw})
        est = self.vehicle.navigation.estimate()
        now = self.now_s()
        error = np.append(target - est.position_m, wrap_angle(yaw - est.yaw_rad))
        window = self._window
        window.append((now, error))
        if len(window) == 1:
            self._first_sample_s = now
        while now - window[0][0] > self.params.settle_s:
            window.popleft()
        self.feedback_message = (f"error {np.abs(error[:3]).max() * 100:.1f} cm, "
                                 f"{math.degrees(abs(error[3])):.1f} deg")
        # Judged once samples have been taken for settle_s (not once the window itself spans settle_s: with
        # ticks that are not exact multiples of the window, as on a vehicle's clock, it never quite does).
        if now - self._first_sample_s < self.params.settle_s - 1e-6:
            return Status.RUNNING
        errors = np.array([e for _, e in self._window])
        tol = np.array([self.params.tolerance_m] * 3 + [self.params.yaw_tolerance_rad])
        if np.all(np.abs(errors.mean(axis=0)) <= tol) and np.all(np.abs(errors[:, :3]) <= 2.0 * tol[:3]):
            return Status.SUCCESS
        return Status.RUNNING


def _pitch_moment_field() -> object:
    return Field(default=0.0, ge=-155.0, le=155.0, description=(
        "Pitch moment requested with the push (N m, positive bow up; 0: none): the feed-forward of the "
        "level hold, or with hold_level false a constant moment of the heave pair, bow against stern."))


def _hold_level_field() -> object:
    return Field(default=True, description=(
        "Hold the vehicle level while pushing: a pose on pitch (0 rad), which the vehicle's controller "
        "holds with the heave pair's moment (its pitch hold). False: the paper's push, the pitch left to "
        "the vehicle's passive stability."))


def _push(behaviour: VehicleBehaviour, force_n: float, pitch_moment_nm: float, hold_level: bool) -> None:
    """The push's requests: X on the wrench controller (and a pitch moment, if one is asked for), w = 0
    and yaw rate = 0 on the velocity controller, and pitch 0 on the pose controller if ``hold_level``."""
    wrench = {"x": force_n} if pitch_moment_nm == 0.0 else {"x": force_n, "pitch": pitch_moment_nm}
    behaviour.send(RequestKind.WRENCH, wrench)
    behaviour.send(RequestKind.TWIST, {"z": 0.0, "yaw": 0.0})
    if hold_level:
        behaviour.send(RequestKind.POSE, {"pitch": 0.0})


class Push(VehicleBehaviour):
    """Step iv: push forward (X = ``force_n`` on the wrench controller) with w = 0 and yaw rate = 0 on the
    velocity controller, and pitch 0 on the pose controller (``hold_level``), until all probes are seated
    (the vehicle's docked-state estimate)."""

    class Params(_Params):
        force_n: float = Field(default=35.0, gt=0, description="Forward force (N); the paper uses 35 N.")
        pitch_moment_nm: float = _pitch_moment_field()  # type: ignore[assignment]
        hold_level: bool = _hold_level_field()  # type: ignore[assignment]
        seated_hold_s: float = Field(default=1.0, ge=0, description="Time seated before success (s).")
        timeout_s: float = Field(default=20.0, gt=0, description="Give up if not seated by then (s).")

    def initialise(self) -> None:
        self._start_s = self.now_s()
        self._seated_since_s: float | None = None
        self.open_docking()

    def update(self) -> Status:
        _push(self, self.params.force_n, self.params.pitch_moment_nm, self.params.hold_level)
        now = self.now_s()
        if self.vehicle.docked():
            if self._seated_since_s is None:
                self._seated_since_s = now
            if now - self._seated_since_s >= self.params.seated_hold_s:
                docking = self.open_docking()
                self.context.report.finish_docking(docking, t_s=now, status="SUCCESS",
                                                   attempts=self.attempt())
                return Status.SUCCESS
            self.feedback_message = "seated"
        else:
            self._seated_since_s = None
            self.feedback_message = "pushing"
        if now - self._start_s >= self.params.timeout_s:
            return self.fail("NOT_SEATED", f"probes not seated after {self.params.timeout_s:g} s of push")
        return Status.RUNNING


class HoldDocked(Push):
    """Keep pushing while docked (the panel has no latch); FAILURE ``PUSHED_OUT`` if the probes leave the
    funnels for longer than ``grace_s``. Run it in a parallel beside the manipulation."""

    class Params(_Params):
        force_n: float = Field(default=35.0, gt=0, description="Forward force (N).")
        pitch_moment_nm: float = _pitch_moment_field()  # type: ignore[assignment]
        hold_level: bool = _hold_level_field()  # type: ignore[assignment]
        grace_s: float = Field(default=1.0, ge=0, description="Time unseated before failing (s).")

    def initialise(self) -> None:
        self._unseated_since_s: float | None = None

    def update(self) -> Status:
        _push(self, self.params.force_n, self.params.pitch_moment_nm, self.params.hold_level)
        now = self.now_s()
        if self.vehicle.docked():
            self._unseated_since_s = None
            self.feedback_message = "docked"
            return Status.RUNNING
        if self._unseated_since_s is None:
            self._unseated_since_s = now
        if now - self._unseated_since_s > self.params.grace_s:
            return self.fail("PUSHED_OUT", "the vehicle left the dock")
        return Status.RUNNING


class Undock(VehicleBehaviour):
    """Stop pushing and back away from the panel along its axis, holding depth and the panel's heading.
    FAILURE ``UNDOCK_TIMEOUT`` if it has not backed ``distance_m`` away within ``timeout_s``."""

    TIMEOUT_REASON = "UNDOCK_TIMEOUT"

    class Params(_Params):
        distance_m: float = Field(default=1.0, gt=0, description="How far to back away (m).")
        speed_mps: float = Field(default=0.2, gt=0, description="Reverse speed (m/s).")
        timeout_s: float = Field(default=30.0, gt=0, description="Give up after this long (s).")

    def initialise(self) -> None:
        est = self.vehicle.navigation.estimate()
        self._start = np.asarray(est.position_m, dtype=float)
        self._start_s = self.now_s()
        lm = self.landmark()
        self._yaw = lm[1] if lm is not None else est.yaw_rad

    def update(self) -> Status:
        est = self.vehicle.navigation.estimate()
        moved_m = float(np.linalg.norm((est.position_m - self._start)[:2]))
        if moved_m >= self.params.distance_m and not self.vehicle.docked():
            return Status.SUCCESS
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail(self.TIMEOUT_REASON, f"backed away only {moved_m:.2f} m")
        self.send(RequestKind.TWIST, {"x": -self.params.speed_mps})
        self.send(RequestKind.POSE, {"z": self._start[2], "yaw": self._yaw})
        self.feedback_message = f"backed {moved_m:.2f} m"
        return Status.RUNNING


class MoveAway(VehicleBehaviour):
    """Go to a position relative to the mapped panel: ``x_m``/``y_m``/``z_m`` in the panel frame, or, with
    ``random: true``, a point drawn from the run's Generator in the given ranges."""

    class Params(_Params):
        x_m: float = Field(default=-3.0, description="Target along the panel axis (m, negative: in front).")
        y_m: float = Field(default=0.0, description="Target to the right of the axis (m).")
        z_m: float = Field(default=0.0, description="Target below the panel centre (m).")
        random: bool = Field(default=False, description="Draw the target instead, in the ranges below.")
        x_range_m: list[float] = Field(default=[-4.0, -3.0], min_length=2, max_length=2,
                                       description="Range of the drawn x (m).")
        y_range_m: list[float] = Field(default=[-1.0, 1.0], min_length=2, max_length=2,
                                       description="Range of the drawn y (m).")
        z_range_m: list[float] | None = Field(default=None, min_length=2, max_length=2,
                                              description="Range of the drawn z (m); none: z_m.")
        yaw_range_rad: list[float] = Field(default=[0.0, 0.0], min_length=2, max_length=2,
                                           description="Range of the drawn heading off the panel's (rad).")
        tolerance_m: float = Field(default=0.3, gt=0, description="Position tolerance (m).")
        yaw_tolerance_rad: float = Field(default=0.1, gt=0,
                                         description="Heading tolerance, with a drawn heading (rad).")

    def initialise(self) -> None:
        p = self.params
        self._yaw_offset_rad = 0.0
        if p.random:
            rng = self.context.rng
            x, y = rng.uniform(*p.x_range_m), rng.uniform(*p.y_range_m)
            z = rng.uniform(*p.z_range_m) if p.z_range_m is not None else p.z_m
            if p.yaw_range_rad[0] != p.yaw_range_rad[1]:
                self._yaw_offset_rad = float(rng.uniform(*p.yaw_range_rad))
            self._target_in_panel = np.array([x, y, z])
        else:
            self._target_in_panel = np.array([p.x_m, p.y_m, p.z_m])

    def update(self) -> Status:
        lm = self.landmark()
        if lm is None:
            return self.fail("NOT_MAPPED", "the panel is not mapped")
        position, yaw = lm
        c, s = math.cos(yaw), math.sin(yaw)
        x, y, z = self._target_in_panel
        target = position + np.array([c * x - s * y, s * x + c * y, z])
        est = self.vehicle.navigation.estimate()
        distance_m = float(np.linalg.norm(target - est.position_m))
        heading = wrap_angle(yaw + self._yaw_offset_rad)
        turned = self._yaw_offset_rad == 0.0 or \
            abs(wrap_angle(heading - est.yaw_rad)) < self.params.yaw_tolerance_rad
        if distance_m < self.params.tolerance_m and turned:
            return Status.SUCCESS
        self.send(RequestKind.POSE, {"x": target[0], "y": target[1], "z": target[2], "yaw": heading})
        self.feedback_message = f"{distance_m:.2f} m to go"
        return Status.RUNNING


class BackAway(Undock):
    """Back away ``distance_m`` along the heading, holding depth and heading (the panel's once it is
    mapped). The same motion as ``undock``, for a vehicle that is not docked: a wider view of a panel that
    is partly out of the front camera's frame. FAILURE ``BACK_AWAY_TIMEOUT`` if it has not backed
    ``distance_m`` away within ``timeout_s`` (a tank wall behind it, say)."""

    TIMEOUT_REASON = "BACK_AWAY_TIMEOUT"
