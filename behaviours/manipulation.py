"""The fixed-base manipulation behaviours (Palomeras et al., IROS 2014, secs. V-VII).

Once the vehicle is docked it is a fixed base for the 4-DoF arm. The behaviours below initialise the arm,
detect the valve and the hot-stab connector with the stereo camera, and drive the end effector through
waypoints defined relative to the detected objects:

==================  ======================================================================================
``initialise_arm``  every joint to its mechanical limit, the hall encoders zeroed there (sec. VI), then the
                    ready pose; FAILURE ``ARM_INIT_FAILED``
``detect_objects``  valve / connector / jaw-marker detection on; keeps the objects' poses in the arm base
                    frame (eq. 15, averaged over a few fresh detections); FAILURE ``NOT_DETECTED``
``move_arm_to``     the tool point to a waypoint on a detected object's axis (eqs. 15-16); FAILURE
                    ``WAYPOINT_NOT_REACHED``
``turn_valve``      pre-manipulation, manipulation, a quarter turn with the jaw rotation, retreat; FAILURE
                    ``VALVE_STUCK`` (after retreating) if the valve does not turn
``unplug``          pre-manipulation, manipulation, close the jaw, pull back along the stab's axis
``plug``            approach the receptacle holding the stab, insert, open the jaw, retreat; FAILURE
                    ``NOT_PLUGGED`` (after backing out, still holding the stab)
``stow_arm``        back the tool away from the panel, then the stowed pose
``set_detectors``   switch detectors on or off (the panel's while docked, where the front camera cannot
                    see it)
==================  ======================================================================================

How a waypoint is computed: the object's pose in the arm base is ``^bM_o = ^bM_c ^cM_o`` (eq. 15), with
``^cM_o`` the stereo detection and ``^bM_c`` the camera's pose in the arm base from the vehicle's layout
(``vehicles/config/layout.yaml``). A waypoint is the point ``offset_m`` along the object's x axis (its axis,
pointing into the panel; negative offsets are in front of it). The arm is driven there with the
resolved-rate law ``qdot = J_e^+ x_e`` (eq. 16, :class:`controllers.resolved_rate.ResolvedRateController`)
on the vehicle's joint estimate, which is the hall readings corrected by the visual-servo offsets (eq. 14)
whenever the jaw marker is seen. As the arm has 4 DoF, the waypoints' orientation is not controlled: the
panel is built so that the forearm's axis lines up with the objects (sec. II).

Visual servoing: every waypoint stage checks, when it is reached, that the jaw marker was seen within
``servo_max_age_s``. If it was not, ``require_servoing: true`` fails with ``NO_SERVOING`` (before touching
anything: the check is at the pre-manipulation waypoint) and ``false`` logs a warning and goes on with the
hall sensors alone.

Every arm behaviour stops the arm when it ends or is halted (a zero joint-velocity request; requests also
expire). A mission keeps the vehicle docked by running the manipulation in a ``parallel`` beside
``hold_docked``, so that a vehicle pushed out of the dock halts the manipulation; a ``try`` cleanup with
``stow_arm`` then retreats the arm before anything else (``missions/triton.yaml``).

Waypoints are reached when the estimated tool point is within ``arm.yaml`` ``waypoint_tolerance_m`` (2 mm,
the paper's mean precision) for ``settle_ticks`` ticks; with the behaviours' 10 Hz requests and the ECA
drivers' minimum speeds, a joint moves at least 3-6 mm at the tool per tick, so where the controller can
improve no further (every joint's next step would overshoot) a waypoint within ``stall_tolerance_m``
counts as reached too. Distances and timeouts: ``vehicles/config/intervention.yaml`` ``manipulation``.

Simplifications: no force sensing, so unplugging cannot tell whether the stab came out and plugging infers
failure from an insertion waypoint that is not reached; the valve's turn is confirmed from the jaw's
rotation and, when the valve is seen after the retreat, from its detected angle.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
from py_trees.common import Access, Status
from pydantic import BaseModel, ConfigDict, Field

from iauv.behaviours.base import IauvBehaviour, MissionContext
from iauv.behaviours.docking import VehicleBehaviour
from iauv.controllers.resolved_rate import ResolvedRateController
from iauv.errors import ConfigError
from iauv.geometry import Array, inv_T
from iauv.perception.markers import T_marker_connector, connector_from_marker
from iauv.vehicles.arm_kinematics import N_JOINTS, ArmKinematics, UnreachableError, load_arm_config
from iauv.vehicles.hal import DetectionKind, Priority, RequestKind
from iauv.vehicles.layout import (
    CONFIG_DIR,
    Positive,
    Strict,
    T_body_arm_base,
    T_body_stereo,
    load_layout,
    load_panel,
)
from iauv.yamlsrc import load_yaml, validate

LOG = logging.getLogger("iauv.mission")


class ManipulationConfig(Strict):
    """The ``manipulation`` section of ``vehicles/config/intervention.yaml``."""

    ready_q_rad: list[float] = Field(min_length=N_JOINTS, max_length=N_JOINTS)
    pre_manipulation_m: Positive
    plug_clearance_m: Positive
    pull_margin_m: float = Field(ge=0)
    insert_overshoot_m: float = Field(ge=0)
    retreat_m: Positive
    joint_tolerance_rad: Positive
    joint_gain_per_s: Positive
    init_speed_radps: Positive
    init_jaw_speed_radps: Positive
    move_timeout_s: Positive
    grasp_offset_m: Positive
    servo_max_age_s: Positive
    fresh_s: Positive
    stall_tolerance_m: Positive
    valve_overturn_rad: float = Field(ge=0)
    seat_margin_m: Positive
    settle_ticks: int = Field(ge=1)


@lru_cache(maxsize=4)
def _load(path: str) -> ManipulationConfig:
    doc = load_yaml(path, error=ConfigError)
    if not isinstance(doc.data, dict) or "manipulation" not in doc.data:
        raise doc.error(ConfigError, "missing section 'manipulation'")
    return validate(ManipulationConfig, doc, error=ConfigError, data=doc.data["manipulation"],
                    prefix=("manipulation",))


def load_manipulation_config(path: str | Path | None = None) -> ManipulationConfig:
    return _load(str(path or CONFIG_DIR / "intervention.yaml"))


_CFG = load_manipulation_config()
_ARM = load_arm_config()
_PANEL = load_panel()
_LAYOUT = load_layout()
#: ^bM_c: the left stereo camera in the arm base, from the vehicle's layout (eq. 15).
T_BASE_CAMERA: Array = inv_T(T_body_arm_base(_LAYOUT)) @ T_body_stereo(_LAYOUT, "left")
_T_MARKER_CONNECTOR = T_marker_connector(_PANEL)
_JAW_TIME_S = _ARM.jaw.actuation_time_s
ObjectName = Literal["valve", "connector"]
_KINDS = {"valve": DetectionKind.VALVE, "connector": DetectionKind.CONNECTOR}
_STORE_KEY = "manipulation/objects"
#: A commanded jaw rotation that moves less than JAW_STALL_RAD in JAW_STALL_S has stalled (this project's
#: choice: the jaw's slowest commanded speed, 0.2 rad/s, turns it 0.2 rad in that time).
JAW_STALL_S = 1.0
JAW_STALL_RAD = 0.01
#: A stalled turn of at least this fraction of the requested one is a valve at its stop, i.e. turned.
TURN_DONE_FRACTION = 0.8
#: A tool driven to a waypoint that moves less than BLOCKED_M in BLOCKED_S is blocked by a contact.
BLOCKED_S = 1.0
BLOCKED_M = 0.001


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _ArmParams(_Params):
    require_servoing: bool = Field(default=False, description="Fail with NO_SERVOING when the jaw marker "
                                   "has not been seen at a waypoint, instead of going on with the hall "
                                   "sensors alone (with a warning).")
    move_timeout_s: float = Field(default=_CFG.move_timeout_s, gt=0,
                                  description="A waypoint not reached within this fails (s).")


@dataclass
class ObjectEstimate:
    """A detected object in the arm base frame (eq. 15): ``T_base_object`` (x along the object's axis,
    into the panel) and, for the valve, its snapped handle angle."""

    name: str
    T_base_object: Array
    t_s: float
    valve_angle_rad: float = 0.0
    samples: int = 1

    def point(self, offset_m: float) -> Array:
        """The point ``offset_m`` along the object's axis (negative: in front of it)."""
        return self.T_base_object[:3, 3] + offset_m * self.T_base_object[:3, 0]


def object_from_detection(name: str, det: Any) -> ObjectEstimate:
    """``^bM_o = ^bM_c ^cM_o`` (eq. 15). The connector's detection is the panel marker beside it: the
    receptacle follows from the measured static transform (sec. V)."""
    T_camera_object = np.asarray(det.T_camera_object, dtype=float)
    if name == "connector":
        T_camera_object = connector_from_marker(T_camera_object, _T_MARKER_CONNECTOR)
    return ObjectEstimate(name=name, T_base_object=T_BASE_CAMERA @ T_camera_object, t_s=float(det.t_s),
                          valve_angle_rad=float(det.extras.get("valve_angle_rad", 0.0)))


def _objects(context: MissionContext) -> dict[str, ObjectEstimate]:
    """The run's store of detected objects (on the run's blackboard)."""
    client = getattr(context, "_manipulation_client", None)
    if client is None:
        client = context.blackboard_client("manipulation")
        client.register_key(key=_STORE_KEY, access=Access.WRITE)
        context._manipulation_client = client  # type: ignore[attr-defined]
    try:
        store = client.get(_STORE_KEY)
    except KeyError:
        store = {}
        client.set(_STORE_KEY, store)
    return store


def joint_rates(q: Array, q_target: Array, dt_s: float, gain_per_s: float, tolerance_rad: float) -> tuple[
        Array, bool]:
    """Joint-space move: ``qdot = gain (q_target - q)`` clipped to each joint's maximum speed; a joint that
    would move slower than its drivers' minimum moves at the minimum, or stops if one period at the minimum
    would overshoot. Returns ``(qdot, reached)``."""
    err = np.asarray(q_target, dtype=float) - np.asarray(q, dtype=float)
    vmin, vmax = _ARM.min_speed_radps, _ARM.max_speed_radps
    qdot = np.clip(gain_per_s * err, -vmax, vmax)
    slow = np.abs(qdot) < vmin
    qdot[slow] = np.where(np.abs(err[slow]) >= 0.5 * vmin[slow] * dt_s, np.sign(err[slow]) * vmin[slow], 0.0)
    done = np.abs(err) <= tolerance_rad
    qdot[done] = 0.0
    return qdot, bool(np.all(done))


# ---------------------------------------------------------------------------------------------------------
# The stage machine shared by the arm behaviours


@dataclass
class Stage:
    """One step of a manipulation. ``kind``:

    - ``joints``: joint-space move to ``q`` (a callable giving the target when the stage starts);
    - ``cartesian``: resolved-rate move of the tool point to ``target`` (a callable giving the base-frame
      point when the stage starts), the jaw rotation driven to ``jaw_angle_rad`` if given;
    - ``rotate``: hold the tool point at ``target`` and turn the jaw by ``turn_rad`` from where it is;
    - ``jaw``: open or close the jaw (``closed``) and wait for it;
    - ``check``: ``check()`` returns None (go on) or ``(reason, message)`` (fail after the retreat).

    ``on_timeout`` is the failure ``(reason, message)`` to report when the stage times out (after the
    behaviour's retreat stages); by default ``WAYPOINT_NOT_REACHED``. ``servo_check`` asks for the
    visual-servoing check when a cartesian stage is reached. ``blocked_within_m`` (cartesian stages): a
    tool that stops moving for ``BLOCKED_S`` while driven is blocked by a contact; blocked within this
    distance of the waypoint the stage is done (an insertion that bottomed out), farther it fails with
    ``on_timeout`` at once.
    """

    name: str
    kind: Literal["joints", "cartesian", "rotate", "jaw", "check"]
    timeout_s: float
    target: Callable[[], Array] | None = None
    q: Callable[[], Array] | None = None
    jaw_angle_rad: float | None = None
    turn_rad: float = 0.0
    closed: bool = False
    check: Callable[[], tuple[str, str] | None] | None = None
    on_timeout: tuple[str, str] | None = None
    servo_check: bool = False
    blocked_within_m: float | None = None


class ArmBehaviour(VehicleBehaviour):
    """Plumbing of the arm behaviours: the nominal kinematics, the resolved-rate controller, arm requests
    under the node's name, a stage machine with a retreat before failing, and the servoing check."""

    Params = _ArmParams
    priority: int = Priority.NORMAL
    #: Detectors switched on while the behaviour runs and off when it ends (they cost time).
    detectors: tuple[DetectionKind, ...] = (DetectionKind.JAW_MARKER,)

    def __init__(self, name: str, params: BaseModel, context: MissionContext) -> None:
        super().__init__(name, params, context)
        self.kin = ArmKinematics(_ARM)
        self.controller = ResolvedRateController(self.kin)
        self.servo_warned = False
        self.reached_log: list[dict[str, Any]] = []   # waypoints reached: name, target, estimate, time

    # -- what subclasses provide --------------------------------------------------------------------------
    def stages(self) -> list[Stage]:
        raise NotImplementedError

    def retreat_stages(self) -> list[Stage]:
        """What to do before reporting a failure (default: nothing more; the arm is stopped)."""
        return []

    # -- vehicle access -----------------------------------------------------------------------------------
    def q_estimated(self) -> Array:
        return np.asarray(self.vehicle.arm.state().joint_positions_rad, dtype=float)

    def tool_base(self) -> Array:
        return self.kin.fk(self.q_estimated())[:3, 3]

    def send_qdot(self, qdot: Array) -> None:
        self.vehicle.arm.request_joint_velocities(np.asarray(qdot, dtype=float), self.name)

    def stop_arm(self) -> None:
        self.send_qdot(np.zeros(N_JOINTS))

    def servoing(self) -> bool:
        det = self.vehicle.perception.latest(DetectionKind.JAW_MARKER)
        return det is not None and self.now_s() - det.t_s <= _CFG.servo_max_age_s

    def object(self, name: str) -> ObjectEstimate | None:
        """The stored estimate of ``name`` (from ``detect_objects``), else one from a fresh detection."""
        stored = _objects(self.context).get(name)
        if stored is not None:
            return stored
        det = self.vehicle.perception.latest(_KINDS[name])
        if det is not None and self.now_s() - det.t_s <= _CFG.fresh_s:
            return object_from_detection(name, det)
        return None

    def ik(self, point_base: Array, jaw_angle_rad: float = 0.0) -> Array:
        """Joints (nominal model) for a tool point, nearest the current estimate."""
        return self.kin.ik(point_base, self.q_estimated(), jaw_angle_rad=jaw_angle_rad)

    # -- the py-trees interface ---------------------------------------------------------------------------
    def enable_detectors(self, kinds: tuple[DetectionKind, ...]) -> None:
        for kind in kinds:
            self.vehicle.perception.enable(kind, True)
            if kind not in self._enabled:
                self._enabled.append(kind)

    def initialise(self) -> None:
        self._enabled: list[DetectionKind] = []
        self.enable_detectors(self.detectors)
        self._failure: tuple[str, str] | None = None
        self._last_tick_s: float | None = None
        self._plan: list[Stage] | None = None
        self._index = 0
        self._stage_start_s = self.now_s()
        self._stage_target: Array | None = None
        self._stage_q: Array | None = None
        self._stage_jaw: float | None = None
        self._settled = 0
        self._retreating = False
        self._jaw_sent_s = 0.0
        st = self.vehicle.arm.state()
        if not st.initialised and self.needs_initialised_arm():
            self._failure = ("ARM_NOT_INITIALISED", "the arm has not been initialised: run initialise_arm")

    def needs_initialised_arm(self) -> bool:
        return True

    def terminate(self, new_status: Status) -> None:
        if self.context.vehicle is not None:
            self.stop_arm()
            for kind in getattr(self, "_enabled", []):
                self.vehicle.perception.enable(kind, False)
            self._enabled = []
        super().terminate(new_status)

    def dt_s(self) -> float:
        now = self.now_s()
        dt = now - self._last_tick_s if self._last_tick_s is not None else 0.1
        self._last_tick_s = now
        return dt if dt > 1e-6 else 0.1

    def update(self) -> Status:
        dt = self.dt_s()
        if self._plan is None:
            if self._failure is not None:
                return self.fail(*self._failure)
            try:
                self._plan = self.stages()
            except _NotAvailable as exc:
                return self.fail(exc.reason, exc.message)
            self._start_stage()
        while self._index < len(self._plan):
            stage = self._plan[self._index]
            outcome = self._run_stage(stage, dt)
            if outcome == "running":
                self.feedback_message = f"{stage.name}"
                return Status.RUNNING
            if outcome == "done":
                self._index += 1
                self._start_stage()
                continue
            # A failure: retreat first (once), then report it.
            if not self._retreating:
                self._failure = outcome  # type: ignore[assignment]
                return self._begin_retreat()
            self._index += 1             # a retreat stage that fails: skip it
            self._start_stage()
        self.stop_arm()
        if self._retreating and self._failure is not None:
            return self.fail(*self._failure)
        return Status.SUCCESS

    def _begin_retreat(self) -> Status:
        self.stop_arm()
        self._retreating = True
        self._plan = self.retreat_stages()
        self._index = 0
        self._start_stage()
        if not self._plan:
            assert self._failure is not None
            return self.fail(*self._failure)
        self.feedback_message = f"retreating ({self._failure[0] if self._failure else ''})"
        return Status.RUNNING

    def _start_stage(self) -> None:
        self._stage_start_s = self.now_s()
        self._settled = 0
        self._stage_target = None
        self._stage_q = None
        self._stage_jaw = None
        assert self._plan is not None
        if self._index >= len(self._plan):
            return
        stage = self._plan[self._index]
        try:
            if stage.target is not None:
                self._stage_target = np.asarray(stage.target(), dtype=float)
            if stage.q is not None:
                self._stage_q = np.asarray(stage.q(), dtype=float)
        except UnreachableError as exc:
            self._stage_target = None
            self._stage_q = None
            self._unreachable = str(exc)
        else:
            self._unreachable = "no target"
        self._stage_jaw = stage.jaw_angle_rad
        self._tool_history: list[tuple[float, Array]] = []
        if stage.kind == "rotate":
            self._rotate_from = float(self.q_estimated()[3])
            self._stage_jaw = self._rotate_from + stage.turn_rad
            self._jaw_history: list[tuple[float, float]] = []
        if stage.kind == "jaw":
            self.vehicle.arm.set_jaw(stage.closed)
            self._jaw_sent_s = self.now_s()

    def _run_stage(self, stage: Stage, dt: float) -> str | tuple[str, str]:
        elapsed = self.now_s() - self._stage_start_s
        timeout = stage.on_timeout or ("WAYPOINT_NOT_REACHED",
                                       f"{stage.name}: not reached within {stage.timeout_s:g} s")
        if stage.kind == "check":
            assert stage.check is not None
            try:
                result = stage.check()
            except _Waiting:
                return "running"
            return "done" if result is None else result
        if stage.kind == "jaw":
            st = self.vehicle.arm.state()
            self.stop_arm()
            if (stage.closed and st.jaw_closed) or (not stage.closed and elapsed >= _JAW_TIME_S + 0.2):
                return "done"
            return timeout if elapsed > stage.timeout_s else "running"
        if stage.kind == "joints":
            if self._stage_q is None:
                return ("WAYPOINT_NOT_REACHED", f"{stage.name}: {self._unreachable}")
            qdot, reached = joint_rates(self.q_estimated(), self._stage_q, dt, _CFG.joint_gain_per_s,
                                        _CFG.joint_tolerance_rad)
            if reached:
                self.stop_arm()
                return "done"
            self.send_qdot(qdot)
            return timeout if elapsed > stage.timeout_s else "running"
        # cartesian / rotate
        if self._stage_target is None:
            return ("WAYPOINT_NOT_REACHED", f"{stage.name}: {self._unreachable}")
        q = self.q_estimated()
        if stage.kind == "rotate":
            stalled_turn = self._jaw_stalled(float(q[3]), stage)
            if stalled_turn is not None:
                self.stop_arm()
                return stalled_turn
        if stage.blocked_within_m is not None:
            blocked = self._blocked(self.kin.fk(q)[:3, 3], stage, stage.blocked_within_m)
            if blocked is not None:
                self.stop_arm()
                return blocked
        qdot = self.controller.update(q, self._stage_target, dt, jaw_angle_rad=self._stage_jaw)
        stalled = not np.any(qdot[:3]) and self.controller.position_error_m <= _CFG.stall_tolerance_m
        jaw_ok = (self._stage_jaw is None
                  or abs(self.controller.jaw_error_rad) <= _ARM.resolved_rate.jaw_tolerance_rad)
        if self.controller.reached or (stalled and jaw_ok):
            self._settled += 1
        else:
            self._settled = 0
        if self._settled >= _CFG.settle_ticks:
            self.stop_arm()
            self.reached_log.append({"stage": stage.name, "t_s": self.now_s(),
                                     "target_base_m": self._stage_target.tolist(),
                                     "estimated_base_m": self.kin.fk(q)[:3, 3].tolist(),
                                     "servoing": self.servoing()})
            if stage.servo_check and not self.servoing():
                if self.params.require_servoing:
                    return ("NO_SERVOING", f"{stage.name}: the jaw marker has not been seen for "
                                           f"{_CFG.servo_max_age_s:g} s")
                if not self.servo_warned:
                    self.servo_warned = True
                    LOG.warning("%s: jaw marker not seen; going on with the hall sensors alone", self.name,
                                extra={"mission_time_s": self.now_s()})
            return "done"
        self.send_qdot(qdot)
        return timeout if elapsed > stage.timeout_s else "running"


    def _blocked(self, tool: Array, stage: Stage, within_m: float) -> str | tuple[str, str] | None:
        """"done" if the tool has been still for ``BLOCKED_S`` within ``within_m`` of the waypoint, the
        stage's failure if it has been still farther away, None while it moves."""
        now = self.now_s()
        self._tool_history.append((now, tool))
        while self._tool_history and now - self._tool_history[0][0] > BLOCKED_S + 1e-9:
            self._tool_history.pop(0)
        oldest_s, oldest = self._tool_history[0]
        if now - oldest_s < BLOCKED_S - 0.05 or float(np.linalg.norm(tool - oldest)) > BLOCKED_M:
            return None
        assert self._stage_target is not None
        if float(np.linalg.norm(self._stage_target - tool)) <= within_m:
            return "done"
        return stage.on_timeout or ("WAYPOINT_NOT_REACHED", f"{stage.name}: blocked")

    def _jaw_stalled(self, q4: float, stage: Stage) -> str | tuple[str, str] | None:
        """A jaw rotation that has stopped moving for ``JAW_STALL_S`` while commanded: "done" if it had
        turned at least ``TURN_DONE_FRACTION`` of the way (the valve at its stop), else the stage's failure
        (a stuck valve holds the jaw)."""
        now = self.now_s()
        self._jaw_history.append((now, q4))
        while self._jaw_history and now - self._jaw_history[0][0] > JAW_STALL_S + 1e-9:
            self._jaw_history.pop(0)
        oldest_s, oldest_q4 = self._jaw_history[0]
        if now - oldest_s < JAW_STALL_S - 0.05 or abs(q4 - oldest_q4) > JAW_STALL_RAD:
            return None
        turned = abs(q4 - self._rotate_from)
        if turned >= TURN_DONE_FRACTION * abs(stage.turn_rad):
            return "done"
        return stage.on_timeout or ("WAYPOINT_NOT_REACHED", f"{stage.name}: the jaw rotation stalled")


class _Waiting(Exception):
    """Raised by a check stage that needs more time."""


class _NotAvailable(Exception):
    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason
        self.message = message


# ---------------------------------------------------------------------------------------------------------
# The behaviours


class InitialiseArm(ArmBehaviour):
    """Arm initialisation (sec. VI): drive every joint against its mechanical limit, zero the relative hall
    encoders there, then go to the ready pose. FAILURE ``ARM_INIT_FAILED``."""

    class Params(_Params):
        speed_radps: float = Field(default=_CFG.init_speed_radps, gt=0,
                                   description="Speed of joints 1-3 towards their limits (rad/s).")
        jaw_speed_radps: float = Field(default=_CFG.init_jaw_speed_radps, gt=0,
                                       description="Speed of the jaw rotation towards its limit (rad/s).")
        timeout_s: float = Field(default=60.0, gt=0, description="Give up after this long (s).")
        ready: bool = Field(default=True, description="Go to the ready pose after zeroing.")

    def needs_initialised_arm(self) -> bool:
        return False

    def initialise(self) -> None:
        super().initialise()
        self._start_s = self.now_s()
        self._zeroed = False
        self._prev_hall: Array | None = None
        self._stalled = np.zeros(N_JOINTS, dtype=int)

    def stages(self) -> list[Stage]:
        ready = Stage("ready pose", "joints", self.params.timeout_s, q=lambda: np.array(_CFG.ready_q_rad),
                      on_timeout=("ARM_INIT_FAILED", "the ready pose was not reached"))
        return [ready] if self.params.ready else []

    def update(self) -> Status:
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("ARM_INIT_FAILED", f"not initialised within {self.params.timeout_s:g} s")
        if self._zeroed:
            return super().update()
        self.dt_s()
        st = self.vehicle.arm.state()
        hall = np.asarray(st.hall_positions_rad, dtype=float)
        direction = np.array([-1.0 if j.init_limit == "lower" else 1.0 for j in _ARM.joints])
        speed = np.array([self.params.speed_radps] * 3 + [self.params.jaw_speed_radps])
        if self._prev_hall is not None:
            still = np.abs(hall - self._prev_hall) < 1e-3
            self._stalled = np.where(np.asarray(st.at_limits) & still, self._stalled + 1, 0)
        self._prev_hall = hall
        if np.all(self._stalled >= 2):
            self.stop_arm()
            try:
                self.vehicle.arm.set_zero()
            except RuntimeError as exc:
                return self.fail("ARM_INIT_FAILED", str(exc))
            self._zeroed = True
            self.feedback_message = "zeroed"
            return Status.RUNNING
        self.send_qdot(direction * speed)
        self.feedback_message = f"to the limits ({int(np.sum(self._stalled >= 2))}/{N_JOINTS})"
        return Status.RUNNING


class DetectObjects(ArmBehaviour):
    """Switch the stereo detectors on (valve, connector marker, jaw marker) and wait for ``samples`` fresh
    detections of each requested object; their poses in the arm base (eq. 15, averaged) are kept for the
    manipulation behaviours. FAILURE ``NOT_DETECTED`` after ``timeout_s``."""

    class Params(_Params):
        objects: list[ObjectName] = Field(default=["valve", "connector"], min_length=1,
                                          description="Objects to detect: valve, connector.")
        samples: int = Field(default=3, ge=1, description="Fresh detections to average per object.")
        timeout_s: float = Field(default=20.0, gt=0, description="Give up after this long (s).")

    def needs_initialised_arm(self) -> bool:
        return False

    def initialise(self) -> None:
        super().initialise()
        self.enable_detectors(tuple(_KINDS[name] for name in self.params.objects))
        self._start_s = self.now_s()
        self._seen: dict[str, list[ObjectEstimate]] = {name: [] for name in self.params.objects}

    def update(self) -> Status:
        self.stop_arm()
        for name in self.params.objects:
            det = self.vehicle.perception.latest(_KINDS[name])
            samples = self._seen[name]
            if det is not None and det.t_s > self._start_s and (not samples or det.t_s > samples[-1].t_s):
                samples.append(object_from_detection(name, det))
        missing = [n for n, s in self._seen.items() if len(s) < self.params.samples]
        if not missing:
            store = _objects(self.context)
            for name, samples in self._seen.items():
                last = samples[-1]
                T = last.T_base_object.copy()
                T[:3, 3] = np.mean([s.T_base_object[:3, 3] for s in samples], axis=0)
                store[name] = ObjectEstimate(name, T, last.t_s, last.valve_angle_rad, len(samples))
            self.feedback_message = "detected " + ", ".join(self.params.objects)
            return Status.SUCCESS
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("NOT_DETECTED", f"{', '.join(missing)} not detected within "
                                             f"{self.params.timeout_s:g} s")
        self.feedback_message = f"waiting for {', '.join(missing)}"
        return Status.RUNNING


class SetDetectors(IauvBehaviour):
    """Switch detectors on or off (each costs time; the mission runs only those it needs). A detector not
    named is left as it is. Docked, the front camera is too close to the panel to detect it, so the
    intervention switches the panel detector off; the docking behaviours switch it on again."""

    class Params(_Params):
        panel: bool | None = Field(default=None, description="Front-camera panel detector.")
        valve: bool | None = Field(default=None, description="Stereo valve detector.")
        connector: bool | None = Field(default=None, description="Stereo marker detector (connector).")
        jaw_marker: bool | None = Field(default=None, description="Stereo jaw-marker detector.")

    def update(self) -> Status:
        for kind in DetectionKind:
            value = getattr(self.params, kind.value)
            if value is not None:
                self.vehicle.perception.enable(kind, bool(value))
        return Status.SUCCESS


class MoveArmTo(ArmBehaviour):
    """Drive the tool point to the point ``offset_m`` along a detected object's axis (eq. 15 for the
    object, eq. 16 for the motion). FAILURE ``WAYPOINT_NOT_REACHED`` on timeout, ``NOT_DETECTED`` if the
    object is not known."""

    class Params(_ArmParams):
        object: ObjectName = Field(description="The object the waypoint is defined on: valve or connector.")
        offset_m: float = Field(default=-_CFG.pre_manipulation_m,
                                description="Along the object's axis (m); negative: in front of it.")
        jaw_angle_rad: float | None = Field(default=0.0, description="Jaw rotation to reach on the way "
                                            "(rad); null keeps it where it is.")
        approach: bool = Field(default=True, description="First a joint-space move near the waypoint "
                                                         "(inverse kinematics), then the resolved-rate one.")

    def stages(self) -> list[Stage]:
        obj = self.object(self.params.object)
        if obj is None:
            raise _NotAvailable("NOT_DETECTED", f"the {self.params.object} has not been detected")
        p = self.params
        point = obj.point(p.offset_m)
        out = []
        if p.approach:
            out.append(Stage("approach", "joints", p.move_timeout_s,
                             q=lambda: self.ik(point, p.jaw_angle_rad or 0.0)))
        out.append(Stage("waypoint", "cartesian", p.move_timeout_s, target=lambda: point,
                         jaw_angle_rad=p.jaw_angle_rad, servo_check=True))
        return out


class TurnValve(ArmBehaviour):
    """Turn the quarter-turn valve (sec. VII): pre-manipulation waypoint in front of the valve, manipulation
    waypoint on it (the V-shaped tool takes the handle), rotate the jaw by ``turn_angle_rad`` (asking for
    ``overturn_rad`` more, so that the turn ends against the valve's stop, where the jaw stalls, rather than
    short of it by the joint estimate's error), retreat to the pre-manipulation waypoint, and check the
    valve's detected angle. FAILURE ``VALVE_STUCK`` (after
    retreating) if the jaw cannot turn or the valve is seen at its old angle."""

    class Params(_ArmParams):
        turn_angle_rad: float = Field(default=_PANEL.valve.turn_angle_rad,
                                      description="Jaw rotation that turns the valve (rad).")
        pre_manipulation_m: float = Field(default=_CFG.pre_manipulation_m, gt=0,
                                          description="Pre-manipulation waypoint in front of the valve (m).")
        overturn_rad: float = Field(default=_CFG.valve_overturn_rad, ge=0,
                                    description="Turn this much further, against the valve's stop (rad).")
        turn_timeout_s: float = Field(default=15.0, gt=0, description="The turn must be done by then (s).")
        verify_timeout_s: float = Field(default=5.0, ge=0, description="How long to look for the valve "
                                        "after the retreat (s); unseen, the jaw's rotation is the evidence.")

    def stages(self) -> list[Stage]:
        valve = self.object("valve")
        if valve is None:
            raise _NotAvailable("NOT_DETECTED", "the valve has not been detected")
        self._valve = valve
        p = self.params
        pre = valve.point(-p.pre_manipulation_m)
        return [
            Stage("approach", "joints", p.move_timeout_s, q=lambda: self.ik(pre, 0.0)),
            Stage("pre-manipulation", "cartesian", p.move_timeout_s, target=lambda: pre, jaw_angle_rad=0.0,
                  servo_check=True),
            Stage("manipulation", "cartesian", p.move_timeout_s, target=lambda: valve.point(0.0),
                  servo_check=True),
            Stage("turn", "rotate", p.turn_timeout_s, target=lambda: valve.point(0.0),
                  turn_rad=p.turn_angle_rad + math.copysign(p.overturn_rad, p.turn_angle_rad),
                  on_timeout=("VALVE_STUCK", "the jaw could not turn the valve: it stalled or timed out")),
            Stage("retreat", "cartesian", p.move_timeout_s, target=lambda: pre),
            Stage("verify", "check", 0.0, check=self._verify_start),
            Stage("look", "check", 0.0, check=self._verify),
        ]

    def retreat_stages(self) -> list[Stage]:
        pre = self._valve.point(-self.params.pre_manipulation_m)
        return [Stage("retreat", "cartesian", self.params.move_timeout_s, target=lambda: pre)]

    def _verify_start(self) -> tuple[str, str] | None:
        self._verify_from_s = self.now_s()
        self.enable_detectors((DetectionKind.VALVE,))
        return None

    def _verify(self) -> tuple[str, str] | None:
        det = self.vehicle.perception.latest(DetectionKind.VALVE)
        expected = (self._valve.valve_angle_rad + self.params.turn_angle_rad) % (2.0 * math.pi)
        if det is not None and det.t_s > self._verify_from_s:
            angle = float(det.extras.get("valve_angle_rad", math.nan))
            error = abs((angle - expected + math.pi) % (2.0 * math.pi) - math.pi)
            if error > math.pi / 4:
                return ("VALVE_STUCK", f"the valve is seen at {math.degrees(angle):.0f} deg, expected "
                                       f"{math.degrees(expected):.0f} deg")
            _objects(self.context)["valve"] = object_from_detection("valve", det)
            return None
        if self.now_s() - self._verify_from_s >= self.params.verify_timeout_s:
            return None                           # not seen: the jaw's rotation is the evidence
        raise _Waiting


class Unplug(ArmBehaviour):
    """Unplug the hot stab (sec. VII): jaw open, pre-manipulation waypoint in front of the handle,
    manipulation waypoint on it, close the jaw, pull back along the stab's axis by the receptacle's
    ``unplug_distance_m`` plus a margin. FAILURE ``WAYPOINT_NOT_REACHED`` (after backing out)."""

    class Params(_ArmParams):
        pre_manipulation_m: float = Field(default=_CFG.pre_manipulation_m, gt=0,
                                          description="Pre-manipulation waypoint in front of the handle (m).")
        grasp_offset_m: float = Field(default=_CFG.grasp_offset_m, gt=0,
                                      description="The handle's grasp point in front of the receptacle (m).")
        pull_m: float = Field(default=_PANEL.connector.unplug_distance_m + _CFG.pull_margin_m, gt=0,
                              description="How far to pull the stab out along its axis (m).")

    def stages(self) -> list[Stage]:
        conn = self.object("connector")
        if conn is None:
            raise _NotAvailable("NOT_DETECTED", "the connector has not been detected")
        self._conn = conn
        p = self.params
        grasp = conn.point(-p.grasp_offset_m)
        pre = conn.point(-p.grasp_offset_m - p.pre_manipulation_m)
        return [
            Stage("open jaw", "jaw", 5.0, closed=False),
            Stage("approach", "joints", p.move_timeout_s, q=lambda: self.ik(pre, 0.0)),
            Stage("pre-manipulation", "cartesian", p.move_timeout_s, target=lambda: pre, jaw_angle_rad=0.0,
                  servo_check=True),
            Stage("manipulation", "cartesian", p.move_timeout_s, target=lambda: grasp, servo_check=True),
            Stage("grasp", "jaw", 5.0, closed=True),
            Stage("unplug", "cartesian", p.move_timeout_s,
                  target=lambda: conn.point(-p.grasp_offset_m - p.pull_m)),
        ]

    def retreat_stages(self) -> list[Stage]:
        pre = self._conn.point(-self.params.grasp_offset_m - self.params.pre_manipulation_m)
        return [Stage("retreat", "cartesian", self.params.move_timeout_s, target=lambda: pre)]


class Plug(ArmBehaviour):
    """Plug the hot stab back (sec. VII), holding it: approach in front of the receptacle (the stab's tip
    clear of the mouth), insert along the axis aiming ``overshoot_m`` past the seat, open the jaw, retreat.
    The insertion is done when the arm stops with the tool within ``overshoot_m + seat_margin_m`` of that
    aim (the stab bottomed out in its seat). FAILURE ``NOT_PLUGGED`` (after backing out to the approach
    waypoint, still holding the stab) if the arm stops farther out (the stab against the panel face beside
    the funnel) or the insertion times out."""

    class Params(_ArmParams):
        grasp_offset_m: float = Field(default=_CFG.grasp_offset_m, gt=0,
                                      description="The handle's grasp point in front of the receptacle (m).")
        clearance_m: float = Field(default=_PANEL.connector.unplug_distance_m + _CFG.plug_clearance_m, gt=0,
                                   description="Approach waypoint: the stab this far out of the seat (m).")
        overshoot_m: float = Field(default=_CFG.insert_overshoot_m, ge=0,
                                   description="Insertion aims this far past the seat (m).")
        seat_margin_m: float = Field(default=_CFG.seat_margin_m, gt=0,
                                     description="The stab bottoming out this close to the expected seat "
                                                 "(beyond the overshoot) is plugged (m).")
        insert_timeout_s: float = Field(default=20.0, gt=0, description="The insertion must be done by "
                                        "then (s).")
        retreat_m: float = Field(default=_CFG.retreat_m, gt=0, description="Retreat after release (m).")

    def stages(self) -> list[Stage]:
        conn = self.object("connector")
        if conn is None:
            raise _NotAvailable("NOT_DETECTED", "the receptacle has not been detected")
        self._conn = conn
        p = self.params
        pre = conn.point(-p.grasp_offset_m - p.clearance_m)
        return [
            Stage("approach", "joints", p.move_timeout_s, q=lambda: self.ik(pre, 0.0)),
            Stage("pre-plug", "cartesian", p.move_timeout_s, target=lambda: pre, jaw_angle_rad=0.0,
                  servo_check=True),
            Stage("insert", "cartesian", p.insert_timeout_s,
                  target=lambda: conn.point(-p.grasp_offset_m + p.overshoot_m),
                  blocked_within_m=p.overshoot_m + p.seat_margin_m,
                  on_timeout=("NOT_PLUGGED", "the stab did not go into the receptacle")),
            Stage("release", "jaw", 5.0, closed=False),
            Stage("retreat", "cartesian", p.move_timeout_s,
                  target=lambda: conn.point(-p.grasp_offset_m - p.retreat_m)),
        ]

    def retreat_stages(self) -> list[Stage]:
        pre = self._conn.point(-self.params.grasp_offset_m - self.params.clearance_m)
        return [Stage("back out", "cartesian", self.params.move_timeout_s, target=lambda: pre)]


class StowArm(ArmBehaviour):
    """Back the tool away from the panel along the arm base's z axis (the panel's normal when docked), then
    fold the arm to its stowed pose. With ``keep_docked`` it also pushes as ``hold_docked`` does while the
    vehicle is docked (without failing if it is not). FAILURE ``WAYPOINT_NOT_REACHED``."""

    class Params(_ArmParams):
        retreat_m: float = Field(default=_CFG.retreat_m, ge=0, description="Back-off before folding (m).")
        keep_docked: bool = Field(default=False, description="Push into the dock while stowing.")
        push_force_n: float = Field(default=35.0, gt=0, description="Push when keep_docked (N).")

    def stages(self) -> list[Stage]:
        p = self.params
        out = []
        if p.retreat_m > 0:
            tool = self.tool_base()
            out.append(Stage("retreat", "cartesian", 10.0,
                             target=lambda: tool - np.array([0.0, 0.0, p.retreat_m]),
                             on_timeout=("RETREAT_SKIPPED", "")))
        out.append(Stage("stow", "joints", p.move_timeout_s, q=lambda: np.array(_ARM.stowed_q_rad)))
        return out

    def update(self) -> Status:
        if self.params.keep_docked and self.vehicle.docked():
            self.send(RequestKind.WRENCH, {"x": self.params.push_force_n})
            self.send(RequestKind.TWIST, {"z": 0.0, "yaw": 0.0})
        return super().update()

    def retreat_stages(self) -> list[Stage]:
        # A retreat that cannot be completed (out of reach) is skipped: go on folding.
        if self._failure is not None and self._failure[0] == "RETREAT_SKIPPED":
            self._failure = None
            LOG.info("%s: RETREAT_SKIPPED: the retreat was not done in time; folding the arm", self.name,
                     extra={"mission_time_s": self.now_s()})
            return [Stage("stow", "joints", self.params.move_timeout_s,
                          q=lambda: np.array(_ARM.stowed_q_rad))]
        return []
