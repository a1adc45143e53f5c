"""The arm's motion behaviours: each moves the arm one way and ends when that motion is done
(Palomeras et al., "I-AUV Docking and Intervention in a Subsea Panel", IROS 2014, secs. VI-VII).

===================  ======================================================================================
``initialise_arm``   every joint against its mechanical limit, the hall encoders zeroed there (sec. VI);
                     SUCCESS once zeroed; FAILURE ``ARM_INIT_FAILED`` (limits not reached in ``timeout_s``,
                     or the vehicle refused the zeroing)
``move_joints``      joint-space move to a named pose (``ready``, ``stowed``, ``calibration``) or to
                     ``q_rad``; SUCCESS within the joint tolerance; FAILURE ``WAYPOINT_NOT_REACHED``
``move_arm_to``      the tool point to the point ``offset_m`` along a detected object's axis (eqs. 15-16),
                     first joint-space near it (``approach``); SUCCESS when reached; FAILURE
                     ``NOT_DETECTED`` (object unknown), ``WAYPOINT_NOT_REACHED`` (timeout, out of reach)
``move_along_tool``  the tool point ``distance_m`` along the object's (or the forearm's) axis from where it
                     is, optionally until a contact; SUCCESS at the end point or at a contact within
                     ``contact_margin_m`` of it; FAILURE ``blocked_reason`` (``BLOCKED``) at a contact short
                     of it, ``timeout_reason`` (``WAYPOINT_NOT_REACHED``) on timeout
``rotate_jaw``       turns the wrist (joint 4) by ``angle_rad`` holding the tool point; SUCCESS when turned,
                     or stalled after most of the turn (against a stop); FAILURE ``stall_reason``
                     (``JAW_STALLED``) if it stalls short of that or times out
``set_jaw``          opens or closes the jaw; SUCCESS when done; FAILURE ``JAW_TIMEOUT``
``stow_arm``         backs the tool off the panel, then folds to the stowed pose; SUCCESS when stowed;
                     FAILURE ``WAYPOINT_NOT_REACHED``
===================  ======================================================================================

Every one stops the arm when it ends or is halted, so a ``try`` cleanup or a higher-priority branch takes
over an arm at rest. A valve turn in YAML (``missions/lib/intervention.yaml`` has the full procedure)::

    sequence:
      - move_arm_to: {object: valve, offset_m: -0.10, approach: true, jaw_angle_rad: 0.0}
      - check_servoing: {require: true}
      - move_arm_to: {object: valve, offset_m: 0.0, approach: false, jaw_angle_rad: null}
      - rotate_jaw: {angle_rad: 1.5708, overturn_rad: 0.1, stall_reason: VALVE_STUCK}
      - move_along_tool: {object: valve, distance_m: -0.10}

Contacts: the arm has no force sensor, so a contact is inferred from the estimated tool point standing
still (less than ``BLOCKED_M`` in ``BLOCKED_S``) while the arm is driven, and a stalled jaw rotation from
joint 4 standing still (less than ``JAW_STALL_RAD`` in ``JAW_STALL_S``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Literal

import numpy as np
from py_trees.common import Status
from pydantic import Field, model_validator

from iauv.behaviours.manipulation import LOG, ArmBehaviour, ArmParams, ObjectName
from iauv.geometry import Array
from iauv.vehicles.arm_kinematics import N_JOINTS
from iauv.vehicles.hal import RequestKind

#: A tool driven to a point that moves less than BLOCKED_M in BLOCKED_S is blocked by a contact (this
#: project's choice: the slowest commanded joint moves the tool 3-6 mm in that time).
BLOCKED_S = 1.0
BLOCKED_M = 0.001
#: A commanded jaw rotation that moves less than JAW_STALL_RAD in JAW_STALL_S has stalled (the jaw's slowest
#: commanded speed, 0.2 rad/s, turns it 0.2 rad in that time).
JAW_STALL_S = 1.0
JAW_STALL_RAD = 0.01
#: A stalled turn of at least this fraction of the requested one is a turn that ended against a stop.
TURN_DONE_FRACTION = 0.8
_REASON = "^[A-Z][A-Z0-9_]*$"


class _StillFor:
    """Whether a value has moved less than ``tolerance`` over the last ``window_s`` (fed once a tick)."""

    def __init__(self, window_s: float, tolerance: float) -> None:
        self.window_s = window_s
        self.tolerance = tolerance
        self._history: deque[tuple[float, Array]] = deque()

    def __call__(self, t_s: float, value: Array | float) -> bool:
        value = np.atleast_1d(np.asarray(value, dtype=float))
        self._history.append((t_s, value))
        while self._history and t_s - self._history[0][0] > self.window_s + 1e-9:
            self._history.popleft()
        oldest_s, oldest = self._history[0]
        moved = float(np.linalg.norm(value - oldest))
        return t_s - oldest_s >= self.window_s - 0.05 and moved <= self.tolerance


class InitialiseArm(ArmBehaviour):
    """Arm initialisation (sec. VI): drive every joint against its mechanical limit and zero the relative
    hall encoders there. SUCCESS once zeroed (the arm stays at its limits: follow with ``move_joints``);
    FAILURE ``ARM_INIT_FAILED`` if the limits are not all reached within ``timeout_s`` or the vehicle
    refuses the zeroing.

    ``initialise_arm: {speed_radps: 0.25, jaw_speed_radps: 0.6}``
    """

    needs_initialised_arm = False

    class Params(ArmParams):
        speed_radps: float = Field(default=0.25, gt=0, description="Speed of joints 1-3 towards their limits "
                                   "(rad/s; this project's choice: a slow, gentle stop against the limits).")
        jaw_speed_radps: float = Field(default=0.6, gt=0, description="Speed of the jaw rotation towards its "
                                       "limit (rad/s; its maximum, arm.yaml).")
        timeout_s: float = Field(default=60.0, gt=0, description="Give up after this long (s).")

    def start(self) -> None:
        self._start_s = self.now_s()
        self._prev_hall: Array | None = None
        self._stalled = np.zeros(N_JOINTS, dtype=int)

    def step(self, dt_s: float) -> Status:
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("ARM_INIT_FAILED",
                             f"the limits were not reached within {self.params.timeout_s:g} s")
        st = self.vehicle.arm.state()
        hall = np.asarray(st.hall_positions_rad, dtype=float)
        direction = np.array([-1.0 if j.init_limit == "lower" else 1.0 for j in self.setup.arm.joints])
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
            self.feedback_message = "zeroed"
            return Status.SUCCESS
        self.send_qdot(direction * speed)
        self.feedback_message = f"to the limits ({int(np.sum(self._stalled >= 2))}/{N_JOINTS})"
        return Status.RUNNING


class MoveJoints(ArmBehaviour):
    """Joint-space move to a named pose or to given joint angles (each joint at most at its maximum speed,
    at least at its drivers' minimum). SUCCESS when every joint is within the joint tolerance; FAILURE
    ``WAYPOINT_NOT_REACHED`` after ``timeout_s``.

    ``move_joints: {pose: ready}`` or ``move_joints: {q_rad: [0.0, 0.2, 1.1, 0.0]}``
    """

    class Params(ArmParams):
        pose: Literal["ready", "stowed", "calibration"] | None = Field(
            default=None,
            description="A named pose: ready (intervention.yaml), stowed or calibration (arm.yaml).")
        q_rad: list[float] | None = Field(default=None, min_length=N_JOINTS, max_length=N_JOINTS,
                                          description="Joint angles (rad), instead of a named pose.")
        timeout_s: float = Field(default=60.0, gt=0, description="Not reached by then fails (s).")

        @model_validator(mode="after")
        def _one_target(self) -> MoveJoints.Params:
            if (self.pose is None) == (self.q_rad is None):
                raise ValueError("give exactly one of 'pose' and 'q_rad'")
            return self

    def start(self) -> None:
        p = self.params
        self._q = self.setup.pose_q_rad(p.pose) if p.pose is not None else np.asarray(p.q_rad, dtype=float)
        self._deadline_s = self.now_s() + p.timeout_s

    def step(self, dt_s: float) -> Status:
        if self.drive_joints(self._q, dt_s):
            return Status.SUCCESS
        if self.now_s() > self._deadline_s:
            return self.fail("WAYPOINT_NOT_REACHED",
                             f"joint pose not reached within {self.params.timeout_s:g} s")
        self.feedback_message = f"to {self.params.pose or 'joint target'}"
        return Status.RUNNING


class MoveArmTo(ArmBehaviour):
    """The tool point to the point ``offset_m`` along a detected object's axis (eq. 15 for the object,
    eq. 16 for the motion): pre-grasp (``offset_m < 0``, in front), grasp (``0`` or the grasp point) or
    post-grasp waypoints. With ``approach`` it first moves joint-space to the inverse-kinematics solution
    near the waypoint. SUCCESS when the waypoint is reached; FAILURE ``NOT_DETECTED`` if the object is not
    known, ``WAYPOINT_NOT_REACHED`` if it is out of reach or not reached within ``timeout_s``.

    ``move_arm_to: {object: valve, offset_m: -0.10, approach: true, jaw_angle_rad: 0.0}``
    """

    class Params(ArmParams):
        object: ObjectName = Field(description="The object the waypoint is defined on: valve or connector.")
        offset_m: float = Field(description="Along the object's axis (m); negative: in front of it.")
        jaw_angle_rad: float | None = Field(default=0.0, description="Jaw rotation to reach on the way "
                                            "(rad); null keeps it where it is.")
        approach: bool = Field(default=True, description="First a joint-space move near the waypoint "
                                                         "(inverse kinematics), then the resolved-rate one.")
        timeout_s: float = Field(default=60.0, gt=0, description="Each of the two moves must be done by "
                                 "then (s; intervention.yaml move_timeout_s).")

    def start(self) -> tuple[str, str] | None:
        obj = self.object(self.params.object)
        if obj is None:
            return ("NOT_DETECTED", f"the {self.params.object} has not been detected")
        self._target = obj.point(self.params.offset_m)
        self._q_approach = (self.kin.ik(self._target, self.q_estimated(),
                                        jaw_angle_rad=self.params.jaw_angle_rad or 0.0)
                            if self.params.approach else None)
        self._deadline_s = self.now_s() + self.params.timeout_s
        return None

    def step(self, dt_s: float) -> Status:
        if self._q_approach is not None:
            if self.drive_joints(self._q_approach, dt_s):
                self._q_approach = None
                self._deadline_s = self.now_s() + self.params.timeout_s
            elif self.now_s() > self._deadline_s:
                return self.fail("WAYPOINT_NOT_REACHED",
                                 f"approach not reached within {self.params.timeout_s:g} s")
            self.feedback_message = "approach"
            return Status.RUNNING
        if self.drive_tool(self._target, dt_s, self.params.jaw_angle_rad):
            return Status.SUCCESS
        if self.now_s() > self._deadline_s:
            return self.fail("WAYPOINT_NOT_REACHED", f"{self.params.object} waypoint at "
                             f"{self.params.offset_m:+.3f} m not reached within {self.params.timeout_s:g} s")
        self.feedback_message = f"to {self.params.offset_m:+.3f} m on the {self.params.object}'s axis"
        return Status.RUNNING


class MoveAlongTool(ArmBehaviour):
    """Move the tool point ``distance_m`` along an axis from where it is now (the pull of an unplugging,
    the push of an insertion, a retreat): the detected ``object``'s axis (into the panel), or without one
    the forearm's axis (the tool frame's z). Positive distances go forwards.

    SUCCESS when the end point is reached. With ``contact_margin_m``, a tool that stands still for
    ``BLOCKED_S`` while driven is in contact: SUCCESS if that is within ``contact_margin_m`` of the end
    point (the stab bottomed out in its seat), else FAILURE ``blocked_reason``. Without it contacts are not
    sensed. FAILURE ``timeout_reason`` after ``timeout_s``, ``NOT_DETECTED`` if ``object`` is not known.

    ``move_along_tool: {object: connector, distance_m: 0.14, contact_margin_m: 0.018,
    blocked_reason: NOT_PLUGGED, timeout_reason: NOT_PLUGGED}``
    """

    class Params(ArmParams):
        distance_m: float = Field(description="How far to move along the axis (m); negative: backwards.")
        object: ObjectName | None = Field(default=None, description="Move along this detected object's axis "
                                          "(valve or connector); null: along the forearm.")
        contact_margin_m: float | None = Field(default=None, gt=0, description="Sense contacts: one within "
                                               "this of the end point succeeds, one farther fails (m).")
        blocked_reason: str = Field(default="BLOCKED", pattern=_REASON,
                                    description="Failure reason of a contact short of the end point.")
        timeout_reason: str = Field(default="WAYPOINT_NOT_REACHED", pattern=_REASON,
                                    description="Failure reason of a timeout.")
        timeout_s: float = Field(default=60.0, gt=0, description="The end point must be reached by then (s).")

    def start(self) -> tuple[str, str] | None:
        if self.params.object is not None:
            obj = self.object(self.params.object)
            if obj is None:
                return ("NOT_DETECTED", f"the {self.params.object} has not been detected")
            axis = obj.axis
        else:
            axis = self.kin.fk(self.q_estimated())[:3, 2]
        self._target = self.tool_base() + self.params.distance_m * axis
        self._still = _StillFor(BLOCKED_S, BLOCKED_M)
        self._deadline_s = self.now_s() + self.params.timeout_s
        return None

    def step(self, dt_s: float) -> Status:
        p = self.params
        if p.contact_margin_m is not None:
            tool = self.tool_base()
            if self._still(self.now_s(), tool):
                self.stop_arm()
                short_m = float(np.linalg.norm(self._target - tool))
                if short_m <= p.contact_margin_m:
                    self.record_waypoint(self._target, tool, contact=True)
                    return Status.SUCCESS
                return self.fail(p.blocked_reason, f"blocked {short_m * 100:.1f} cm short of the end point")
        if self.drive_tool(self._target, dt_s):
            return Status.SUCCESS
        if self.now_s() > self._deadline_s:
            return self.fail(p.timeout_reason, f"{p.distance_m:+.3f} m along the axis not done within "
                                               f"{p.timeout_s:g} s")
        self.feedback_message = f"{p.distance_m:+.3f} m along the axis"
        return Status.RUNNING


class RotateJaw(ArmBehaviour):
    """Turn the wrist (the jaw rotation, joint 4) by ``angle_rad`` from where it is, holding the tool point
    where it was when the behaviour started (eq. 16 keeps it there). It asks for ``overturn_rad`` more than
    the turn, so that a turn against a stop ends there (the jaw stalls) rather than short of it by the
    joint estimate's error.

    SUCCESS when the requested rotation is reached, or when the jaw stalls after at least
    ``TURN_DONE_FRACTION`` (80 %) of ``angle_rad``; FAILURE ``stall_reason`` if it stalls short of that
    (a stuck valve holds the jaw) or the turn is not done within ``timeout_s``.

    ``rotate_jaw: {angle_rad: 1.5708, overturn_rad: 0.1, stall_reason: VALVE_STUCK}``
    """

    class Params(ArmParams):
        angle_rad: float = Field(description="Wrist rotation (rad), signed.")
        overturn_rad: float = Field(default=0.0, ge=0, description="Ask for this much more, to end against "
                                    "a stop (rad).")
        stall_reason: str = Field(default="JAW_STALLED", pattern=_REASON,
                                  description="Failure reason of a turn that stalls short or times out.")
        timeout_s: float = Field(default=15.0, gt=0, description="The turn must be done by then (s).")

    def start(self) -> None:
        self._hold = self.tool_base()
        self._from_rad = float(self.q_estimated()[3])
        p = self.params
        self._jaw_target = self._from_rad + p.angle_rad + math.copysign(p.overturn_rad, p.angle_rad)
        self._still = _StillFor(JAW_STALL_S, JAW_STALL_RAD)
        self._deadline_s = self.now_s() + p.timeout_s

    def step(self, dt_s: float) -> Status:
        p = self.params
        q4 = float(self.q_estimated()[3])
        turned = abs(q4 - self._from_rad)
        if self._still(self.now_s(), q4):
            self.stop_arm()
            if turned >= TURN_DONE_FRACTION * abs(p.angle_rad):
                return Status.SUCCESS
            return self.fail(p.stall_reason, f"the jaw stalled after {math.degrees(turned):.0f} deg of "
                                             f"{math.degrees(p.angle_rad):.0f} deg")
        if self.drive_tool(self._hold, dt_s, self._jaw_target):
            return Status.SUCCESS
        if self.now_s() > self._deadline_s:
            return self.fail(p.stall_reason, f"the turn was not done within {p.timeout_s:g} s")
        self.feedback_message = f"turned {math.degrees(turned):.0f} deg"
        return Status.RUNNING


class SetJaw(ArmBehaviour):
    """Open or close the jaw and wait for it. Closing is done when the vehicle reports the jaw closed;
    opening (no sensor says so) after the jaw's actuation time plus 0.2 s. SUCCESS then; FAILURE
    ``JAW_TIMEOUT`` after ``timeout_s``.

    ``set_jaw: {closed: true}``
    """

    detectors = ()

    class Params(ArmParams):
        closed: bool = Field(description="true: close (grasp); false: open (release).")
        timeout_s: float = Field(default=5.0, gt=0, description="Give up after this long (s).")

    def start(self) -> None:
        self.vehicle.arm.set_jaw(self.params.closed)
        self._sent_s = self.now_s()

    def step(self, dt_s: float) -> Status:
        self.stop_arm()
        elapsed = self.now_s() - self._sent_s
        if self.params.closed and self.vehicle.arm.state().jaw_closed:
            return Status.SUCCESS
        if not self.params.closed and elapsed >= self.setup.arm.jaw.actuation_time_s + 0.2:
            return Status.SUCCESS
        if elapsed > self.params.timeout_s:
            return self.fail("JAW_TIMEOUT", f"the jaw did not {'close' if self.params.closed else 'open'} "
                                            f"within {self.params.timeout_s:g} s")
        return Status.RUNNING


class StowArm(ArmBehaviour):
    """Back the tool away from the panel by ``retreat_m`` along the arm base's z axis (the panel's normal
    when docked; skipped after 10 s or if out of reach), then fold the arm to its stowed pose. With
    ``keep_docked`` it also pushes as ``hold_docked`` does while the vehicle is docked (without failing if
    it is not): the retreat of a ``try`` cleanup, where ``hold_docked`` no longer runs. SUCCESS when stowed;
    FAILURE ``WAYPOINT_NOT_REACHED``.

    ``stow_arm: {keep_docked: true}``
    """

    class Params(ArmParams):
        retreat_m: float = Field(default=0.10, ge=0, description="Back-off before folding (m; "
                                 "intervention.yaml retreat_m).")
        keep_docked: bool = Field(default=False, description="Push into the dock while stowing.")
        push_force_n: float = Field(default=35.0, gt=0, description="Push when keep_docked (N; the paper's "
                                    "docking push).")
        timeout_s: float = Field(default=60.0, gt=0,
                                 description="The stowed pose must be reached by then (s).")

    RETREAT_TIMEOUT_S = 10.0

    def start(self) -> None:
        self._retreat: Array | None = None
        if self.params.retreat_m > 0:
            self._retreat = self.tool_base() - np.array([0.0, 0.0, self.params.retreat_m])
        self._phase_end_s = self.now_s() + (self.RETREAT_TIMEOUT_S if self._retreat is not None
                                            else self.params.timeout_s)

    def step(self, dt_s: float) -> Status:
        if self.params.keep_docked and self.vehicle.docked():
            self.send(RequestKind.WRENCH, {"x": self.params.push_force_n})
            self.send(RequestKind.TWIST, {"z": 0.0, "yaw": 0.0})
        if self._retreat is not None:
            reached = self.drive_tool(self._retreat, dt_s)
            if not reached and self.now_s() > self._phase_end_s:
                # A retreat that cannot be completed (out of reach, a joint that does not move) is skipped:
                # recorded as an info line, not a failure, and the arm is folded.
                LOG.info("%s: RETREAT_SKIPPED: the retreat was not done in time; folding the arm", self.name,
                         extra={"mission_time_s": self.now_s()})
            if reached or self.now_s() > self._phase_end_s:
                self._retreat = None
                self._phase_end_s = self.now_s() + self.params.timeout_s
            self.feedback_message = "retreat"
            return Status.RUNNING
        if self.drive_joints(self.setup.pose_q_rad("stowed"), dt_s):
            return Status.SUCCESS
        if self.now_s() > self._phase_end_s:
            return self.fail("WAYPOINT_NOT_REACHED",
                             f"stowed pose not reached within {self.params.timeout_s:g} s")
        self.feedback_message = "stow"
        return Status.RUNNING
