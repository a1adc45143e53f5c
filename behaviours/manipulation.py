"""What every arm behaviour shares: the detected objects, the arm's set-up, and the arm behaviour base class
(Palomeras et al., "I-AUV Docking and Intervention in a Subsea Panel", IROS 2014, secs. V-VII).

Once the vehicle is docked it is a fixed base for the 4-DoF arm. The manipulation procedure (approach an
object, check the visual servoing, grasp, turn, pull out, push in, release, retreat) is written in YAML as
subtrees of small arm behaviours (``missions/lib/intervention.yaml``), so that ``iauv show``, traces,
coverage and node-triggered faults see every step and a user can change the procedure without Python.
The behaviours themselves live in two modules:

- :mod:`iauv.behaviours.arm_motion`: ``initialise_arm``, ``move_joints``, ``move_arm_to``,
  ``move_along_tool``, ``rotate_jaw``, ``set_jaw``, ``stow_arm``;
- :mod:`iauv.behaviours.arm_sensing`: ``detect_objects``, ``wait_for_detection``, ``check_servoing``,
  ``check_valve_angle``, ``calibrate_camera``, ``set_detectors``.

This module holds what they share.

**Objects.** ``detect_objects`` keeps each object's pose in the arm base frame on the run's blackboard,
``^bM_o = ^bM_c ^cM_o`` (eq. 15), with ``^cM_o`` the stereo detection and ``^bM_c`` the camera's pose in
the arm base (the vehicle's calibration, :meth:`ArmSetup.T_base_camera`). A waypoint is the point
``offset_m`` along the object's x axis (its axis, pointing into the panel; negative offsets are in front
of it). The connector's detection is the panel marker beside the receptacle; the receptacle follows from
the measured static transform (sec. V).

**Motion.** The behaviours send tool-point and joint targets to the vehicle (``vehicle.arm.request_tool``,
``request_joints``); the vehicle's arm service (``stack/arm.py``) drives a tool point with the resolved-rate
law ``qdot = J_e^+ x_e`` (eq. 16, :class:`iauv.controllers.resolved_rate.ResolvedRateController`) on its
joint estimate, the hall readings corrected by the visual-servo offsets (eq. 14) whenever the jaw marker
is seen, and reports how the request is going (``goal_status``); the behaviours decide when it is done.
As the arm has 4 DoF the waypoints' orientation is not controlled: the panel is built so that the
forearm's axis lines up with the objects (sec. II). A waypoint is reached when the estimated tool point
is within ``waypoint_tolerance_m`` (2 mm, the paper's mean precision) for ``settle_ticks`` ticks; with
10 Hz control and the ECA drivers' minimum speeds a joint moves at least 3-6 mm at the tool per tick, so
where the controller can improve no further (every joint's next step would overshoot) a waypoint within
``stall_tolerance_m`` counts as reached too (``vehicles/config/intervention.yaml``).

Every arm behaviour stops the arm when it ends or is halted (a zero joint-velocity request; requests also
expire), switches off the detectors it switched on, and, unless it says otherwise, fails with
``ARM_NOT_INITIALISED`` on an arm that ``initialise_arm`` has not initialised. Every waypoint an arm
behaviour reaches goes into the run summary's ``arm_waypoints``: the waypoint and the estimated tool
point; on a simulation an observer of the tooling adds the true error, for analysis only.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
from py_trees.common import Access, Status
from pydantic import BaseModel, ConfigDict, Field

from iauv.behaviours.base import MissionContext
from iauv.behaviours.docking import VehicleBehaviour
from iauv.errors import ConfigError
from iauv.geometry import Array, inv_T
from iauv.perception.markers import T_marker_connector, connector_from_marker
from iauv.vehicles.arm_kinematics import N_JOINTS, ArmConfig, ArmKinematics, UnreachableError
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import CONFIG_DIR, Positive, Strict, load_panel
from iauv.yamlsrc import load_yaml, validate

LOG = logging.getLogger("iauv.mission")

ObjectName = Literal["valve", "connector"]
KINDS = {"valve": DetectionKind.VALVE, "connector": DetectionKind.CONNECTOR}
_STORE_KEY = "manipulation/objects"


class ManipulationConfig(Strict):
    """The ``manipulation`` section of ``vehicles/config/intervention.yaml`` (sources there)."""

    ready_q_rad: list[float] = Field(min_length=N_JOINTS, max_length=N_JOINTS)
    servo_max_age_s: Positive
    fresh_s: Positive
    stall_tolerance_m: Positive
    settle_ticks: int = Field(ge=1)


def load_manipulation_config(path: str | Path | None = None) -> ManipulationConfig:
    doc = load_yaml(str(path or CONFIG_DIR / "intervention.yaml"), error=ConfigError)
    if not isinstance(doc.data, dict) or "manipulation" not in doc.data:
        raise doc.error(ConfigError, "missing section 'manipulation'")
    return validate(ManipulationConfig, doc, error=ConfigError, data=doc.data["manipulation"],
                    prefix=("manipulation",))


@dataclass(frozen=True)
class ArmSetup:
    """What the arm behaviours need to know about the arm, asked of the vehicle: its description (``arm``:
    the nominal kinematic model, joint limits and speeds, named poses) and ``^bM_c`` (the left stereo
    camera in the arm base, eq. 15: from the jaw marker once calibrated, eq. 12); with the behaviours' own
    motion tolerances (``motion``) and the connector's static transform from the panel marker beside it
    (the panel's description)."""

    arm: ArmConfig
    motion: ManipulationConfig
    T_base_camera: Array
    T_marker_connector: Array

    def pose_q_rad(self, pose: str) -> Array:
        """A named joint pose: ``ready``, ``stowed`` or ``calibration``."""
        table = {"ready": self.motion.ready_q_rad, "stowed": self.arm.stowed_q_rad,
                 "calibration": self.arm.calibration_q_rad}
        return np.asarray(table[pose], dtype=float)


@lru_cache(maxsize=1)
def _procedure_config() -> tuple[ManipulationConfig, Array]:
    """The motion tolerances and the panel's marker-to-connector transform (read once, on first use)."""
    return load_manipulation_config(), T_marker_connector(load_panel())


def arm_setup(vehicle: Any) -> ArmSetup:
    """The arm's set-up, from what ``vehicle`` reports now (its calibration changes with eq. 12)."""
    motion, T_marker_conn = _procedure_config()
    return ArmSetup(arm=vehicle.arm.config(), motion=motion,
                    T_base_camera=np.asarray(vehicle.arm.camera_calibration(), dtype=float),
                    T_marker_connector=T_marker_conn)


# ---------------------------------------------------------------------------------------------------------
# Detected objects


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

    @property
    def axis(self) -> Array:
        """The object's axis in the arm base frame (unit, into the panel)."""
        return self.T_base_object[:3, 0].copy()


def object_from_detection(name: str, det: Any, setup: ArmSetup) -> ObjectEstimate:
    """``^bM_o = ^bM_c ^cM_o`` (eq. 15); the connector through the marker beside it (sec. V)."""
    T_camera_object = np.asarray(det.T_camera_object, dtype=float)
    if name == "connector":
        T_camera_object = connector_from_marker(T_camera_object, setup.T_marker_connector)
    return ObjectEstimate(name=name, T_base_object=setup.T_base_camera @ T_camera_object, t_s=float(det.t_s),
                          valve_angle_rad=float(det.extras.get("valve_angle_rad", 0.0)))


def objects(context: MissionContext) -> dict[str, ObjectEstimate]:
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


# ---------------------------------------------------------------------------------------------------------
# The base class


class ArmParams(BaseModel):
    """The base of every arm behaviour's parameter model."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class ArmBehaviour(VehicleBehaviour):
    """Plumbing of the arm behaviours: the arm's set-up, arm (and motion) requests under the node's name,
    detectors switched on for the behaviour's life, the resolved-rate drive to a tool point, and the run
    summary's record of reached waypoints. Subclasses implement ``start()`` (None, or a
    ``(reason, message)`` failure to report on the first tick) and ``step(dt_s)`` (a py-trees status)."""

    #: Detectors switched on while the behaviour runs and off when it ends (they cost time).
    detectors: tuple[DetectionKind, ...] = (DetectionKind.JAW_MARKER,)
    #: Fail with ARM_NOT_INITIALISED on an arm that has not been initialised.
    needs_initialised_arm: bool = True

    # -- the py-trees interface ---------------------------------------------------------------------------
    def initialise(self) -> None:
        self.setup = arm_setup(self.vehicle)
        self.kin = ArmKinematics(self.setup.arm)
        self._enabled: list[DetectionKind] = []
        self.enable_detectors(self.detectors)
        self._last_tick_s: float | None = None
        self._settled = 0
        self._start_failure: tuple[str, str] | None = None
        if self.needs_initialised_arm and not self.vehicle.arm.state().initialised:
            self._start_failure = ("ARM_NOT_INITIALISED", "the arm has not been initialised: run "
                                                          "initialise_arm")
            return
        try:
            self._start_failure = self.start()
        except UnreachableError as exc:
            self._start_failure = ("WAYPOINT_NOT_REACHED", f"out of the arm's reach: {exc}")

    def update(self) -> Status:
        dt = self.dt_s()
        if self._start_failure is not None:
            return self.fail(*self._start_failure)
        return self.step(dt)

    def terminate(self, new_status: Status) -> None:
        if self.context.vehicle is not None and hasattr(self, "_enabled"):
            self.stop_arm()
            for kind in self._enabled:
                self.vehicle.perception.enable(kind, False)
            self._enabled = []
        super().terminate(new_status)

    # -- what subclasses provide --------------------------------------------------------------------------
    def start(self) -> tuple[str, str] | None:
        return None

    def step(self, dt_s: float) -> Status:
        raise NotImplementedError

    # -- vehicle access -----------------------------------------------------------------------------------
    def dt_s(self) -> float:
        now = self.now_s()
        dt = now - self._last_tick_s if self._last_tick_s is not None else 0.1
        self._last_tick_s = now
        return dt if dt > 1e-6 else 0.1

    def enable_detectors(self, kinds: tuple[DetectionKind, ...]) -> None:
        for kind in kinds:
            self.vehicle.perception.enable(kind, True)
            if kind not in self._enabled:
                self._enabled.append(kind)

    def q_estimated(self) -> Array:
        return np.asarray(self.vehicle.arm.state().joint_positions_rad, dtype=float)

    def tool_base(self) -> Array:
        """The estimated tool point in the arm base frame."""
        return self.kin.fk(self.q_estimated())[:3, 3]

    def send_qdot(self, qdot: Array) -> None:
        self.vehicle.arm.request_joint_velocities(np.asarray(qdot, dtype=float), self.name)

    def stop_arm(self) -> None:
        self.send_qdot(np.zeros(N_JOINTS))

    def jaw_marker_age_s(self) -> float:
        det = self.vehicle.perception.latest(DetectionKind.JAW_MARKER)
        return float("inf") if det is None else self.now_s() - det.t_s

    def servoing(self) -> bool:
        return self.jaw_marker_age_s() <= self.setup.motion.servo_max_age_s

    def object(self, name: str) -> ObjectEstimate | None:
        """The stored estimate of ``name`` (from ``detect_objects``), else one from a fresh detection."""
        stored = objects(self.context).get(name)
        if stored is not None:
            return stored
        det = self.vehicle.perception.latest(KINDS[name])
        if det is not None and self.now_s() - det.t_s <= self.setup.motion.fresh_s:
            return object_from_detection(name, det, self.setup)
        return None

    # -- motion -------------------------------------------------------------------------------------------
    def drive_joints(self, q_target: Array, dt_s: float) -> bool:
        """One tick of a joint-space move, asked of the vehicle; True (arm stopped) once every joint is
        within the vehicle's joint tolerance."""
        self.vehicle.arm.request_joints(q_target, self.name)
        status = self.vehicle.arm.goal_status(self.name)
        if status is not None and status.reached:
            self.stop_arm()
            return True
        return False

    def drive_tool(self, target_base_m: Array, dt_s: float, jaw_angle_rad: float | None = None) -> bool:
        """One tick of the drive of the tool point to ``target_base_m``, the jaw rotation to
        ``jaw_angle_rad`` (None: held), asked of the vehicle, whose resolved-rate control (eq. 16) moves
        the arm. True, with the arm stopped and the waypoint recorded, once it has been reached for
        ``settle_ticks`` ticks (or the control has stalled within ``stall_tolerance_m`` with the jaw on
        target)."""
        self.vehicle.arm.request_tool(target_base_m, self.name, jaw_angle_rad=jaw_angle_rad)
        status = self.vehicle.arm.goal_status(self.name)
        if status is None:
            self._settled = 0
            return False
        jaw_ok = (jaw_angle_rad is None
                  or abs(status.jaw_error_rad) <= self.setup.arm.resolved_rate.jaw_tolerance_rad)
        stalled = status.stalled and status.position_error_m <= self.setup.motion.stall_tolerance_m
        self._settled = self._settled + 1 if (status.reached or (stalled and jaw_ok)) else 0
        if self._settled >= self.setup.motion.settle_ticks:
            self.stop_arm()
            self.record_waypoint(target_base_m, self.tool_base())
            return True
        return False

    def record_waypoint(self, target_base_m: Array, estimated_base_m: Array, contact: bool = False) -> None:
        """The run summary's ``arm_waypoints`` entry of a reached waypoint (``contact``: ended by a contact
        short of it, e.g. a stab bottoming out): the waypoint in the arm base and in the camera frame
        (where its object was seen), and the estimated tool point. The true error is added from outside
        the tree, for reports only (:class:`iauv.tools.observers.ArmWaypointObserver`)."""
        target = np.asarray(target_base_m, dtype=float)
        target_camera_m = (inv_T(self.setup.T_base_camera) @ np.append(target, 1.0))[:3]
        self.context.report.add_arm_waypoint(
            node=self.name, t_s=self.now_s(), target_base_m=target.tolist(),
            target_camera_m=target_camera_m.tolist(),
            estimated_base_m=np.asarray(estimated_base_m, dtype=float).tolist(),
            servoing=self.servoing(), contact=contact)


__all__ = ["ArmBehaviour", "ArmParams", "ArmSetup", "ObjectEstimate", "arm_setup", "objects",
           "object_from_detection", "KINDS", "LOG"]
