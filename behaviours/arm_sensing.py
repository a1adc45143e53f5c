"""The arm's sensing behaviours: detect the objects to manipulate, check the visual servoing, confirm a
valve turn, calibrate the camera with the jaw marker (Palomeras et al., IROS 2014, secs. V-VII, eqs. 12-15).

======================  ===================================================================================
``detect_objects``      valve / connector detection on; waits for ``samples`` fresh detections of each
                        and keeps their poses in the arm base (eq. 15, averaged); FAILURE ``NOT_DETECTED``
``wait_for_detection``  waits for one detection of a kind newer than its start; FAILURE ``NOT_DETECTED``
``check_servoing``      the jaw marker seen within ``max_age_s`` (eqs. 13-14 correct the joints); FAILURE
                        ``NO_SERVOING`` with ``require``, else a warning and SUCCESS on the hall sensors
``check_valve_angle``   looks for the valve and compares its handle angle with the expected one; FAILURE
                        ``VALVE_STUCK`` if seen at another angle (unseen: SUCCESS, see below)
``calibrate_camera``    eq. 12 with the arm still: the camera's pose in the arm base from the jaw marker,
                        computed by the vehicle; FAILURE ``NOT_DETECTED``, ``CALIBRATION_FAILED``
``set_detectors``       switches detectors on or off; SUCCESS
======================  ===================================================================================

A grasp preceded by a servo check, in YAML::

    sequence:
      - wait_for_detection: {kind: jaw_marker, timeout_s: 5}
      - check_servoing: {require: true}
      - move_arm_to: {object: valve, offset_m: 0.0, approach: false, jaw_angle_rad: null}

Simplification: the valve's turn is confirmed from the jaw's rotation (``rotate_jaw``) and, when the valve
is seen after the retreat, from its detected angle; ``check_valve_angle`` succeeds when the valve is not
seen within ``timeout_s`` (the jaw's rotation is then the only evidence).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from py_trees.common import Status
from pydantic import Field

from iauv.behaviours.base import IauvBehaviour
from iauv.behaviours.manipulation import (
    KINDS,
    LOG,
    ArmBehaviour,
    ArmParams,
    ObjectEstimate,
    ObjectName,
    object_from_detection,
    objects,
)
from iauv.vehicles.hal import DetectionKind


class DetectObjects(ArmBehaviour):
    """Switch the stereo detectors on (the objects', and the jaw marker's) and wait for ``samples`` fresh
    detections of each requested object; their poses in the arm base (eq. 15, positions averaged) are kept
    on the run's blackboard for the arm behaviours. SUCCESS then; FAILURE ``NOT_DETECTED`` after
    ``timeout_s``.

    ``detect_objects: {objects: [valve, connector], samples: 3}``
    """

    needs_initialised_arm = False

    class Params(ArmParams):
        objects: list[ObjectName] = Field(default=["valve", "connector"], min_length=1,
                                          description="Objects to detect: valve, connector.")
        samples: int = Field(default=3, ge=1, description="Fresh detections to average per object.")
        timeout_s: float = Field(default=20.0, gt=0, description="Give up after this long (s).")

    def start(self) -> None:
        self.enable_detectors(tuple(KINDS[name] for name in self.params.objects))
        self._start_s = self.now_s()
        self._seen: dict[str, list[ObjectEstimate]] = {name: [] for name in self.params.objects}

    def step(self, dt_s: float) -> Status:
        self.stop_arm()
        for name in self.params.objects:
            det = self.vehicle.perception.latest(KINDS[name])
            samples = self._seen[name]
            if det is not None and det.t_s > self._start_s and (not samples or det.t_s > samples[-1].t_s):
                samples.append(object_from_detection(name, det, self.setup))
        missing = [n for n, s in self._seen.items() if len(s) < self.params.samples]
        if not missing:
            store = objects(self.context)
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


class WaitForDetection(ArmBehaviour):
    """Switch a detector on and wait for one detection of that kind newer than the behaviour's start; the
    arm is held still. SUCCESS then; FAILURE ``NOT_DETECTED`` after ``timeout_s``.

    ``wait_for_detection: {kind: jaw_marker, timeout_s: 5}``
    """

    needs_initialised_arm = False
    detectors = ()

    class Params(ArmParams):
        kind: Literal["panel", "valve", "connector", "jaw_marker"] = Field(
            description="panel, valve, connector or jaw_marker.")
        timeout_s: float = Field(default=5.0, gt=0, description="Give up after this long (s).")

    def start(self) -> None:
        self._kind = DetectionKind(self.params.kind)
        self.enable_detectors((self._kind,))
        self._start_s = self.now_s()

    def step(self, dt_s: float) -> Status:
        self.stop_arm()
        det = self.vehicle.perception.latest(self._kind)
        if det is not None and det.t_s > self._start_s:
            return Status.SUCCESS
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("NOT_DETECTED", f"no {self.params.kind} detection within "
                                             f"{self.params.timeout_s:g} s")
        self.feedback_message = f"waiting for the {self.params.kind}"
        return Status.RUNNING


class CheckServoing(ArmBehaviour):
    """Is the visual servoing on? The jaw marker must have been seen within ``max_age_s``, so that the
    vehicle's joint estimate is the hall readings corrected by the marker (eqs. 13-14). SUCCESS if it was;
    otherwise FAILURE ``NO_SERVOING`` with ``require: true`` (put the check before touching anything), or a
    warning and SUCCESS with ``require: false`` (the work goes on with the hall sensors alone).

    ``check_servoing: {require: true, max_age_s: 5.0}``
    """

    detectors = ()

    class Params(ArmParams):
        require: bool = Field(default=False, description="Fail with NO_SERVOING instead of going on with "
                                                         "the hall sensors alone (with a warning).")
        max_age_s: float = Field(default=5.0, gt=0, description="A jaw-marker detection older than this "
                                 "does not count (s; intervention.yaml servo_max_age_s).")

    def step(self, dt_s: float) -> Status:
        age_s = self.jaw_marker_age_s()
        if age_s <= self.params.max_age_s:
            self.feedback_message = f"servoing (marker {age_s:.1f} s old)"
            return Status.SUCCESS
        message = f"the jaw marker has not been seen for {self.params.max_age_s:g} s"
        if self.params.require:
            return self.fail("NO_SERVOING", message)
        LOG.warning("[%.1f s] %s: jaw marker not seen; going on with the hall sensors alone", self.now_s(),
                    self.name)
        self.feedback_message = "hall sensors alone"
        return Status.SUCCESS


class CheckValveAngle(ArmBehaviour):
    """Confirm a valve turn: switch the valve detector on and look for the valve for up to ``timeout_s``.
    Seen within ``tolerance_rad`` of the detected angle before the turn plus ``turned_by_rad``: SUCCESS (the
    stored valve estimate is renewed). Seen at another angle: FAILURE ``VALVE_STUCK``. Not seen within
    ``timeout_s``: SUCCESS (the jaw's rotation is the evidence). FAILURE ``NOT_DETECTED`` if the valve was
    never detected before.

    ``check_valve_angle: {turned_by_rad: 1.5708, timeout_s: 5}``
    """

    needs_initialised_arm = False
    detectors = (DetectionKind.VALVE,)

    class Params(ArmParams):
        turned_by_rad: float = Field(description="The turn to confirm (rad), signed.")
        tolerance_rad: float = Field(default=math.pi / 4, gt=0, description="Accepted angle error (rad; half "
                                     "the angle between two of the handle's positions).")
        timeout_s: float = Field(default=5.0, ge=0, description="How long to look for the valve (s).")

    def start(self) -> tuple[str, str] | None:
        valve = objects(self.context).get("valve")
        if valve is None:
            return ("NOT_DETECTED", "the valve has not been detected before the turn")
        self._expected = (valve.valve_angle_rad + self.params.turned_by_rad) % (2.0 * math.pi)
        self._start_s = self.now_s()
        return None

    def step(self, dt_s: float) -> Status:
        self.stop_arm()
        det = self.vehicle.perception.latest(DetectionKind.VALVE)
        if det is not None and det.t_s > self._start_s:
            angle = float(det.extras.get("valve_angle_rad", math.nan))
            error = abs((angle - self._expected + math.pi) % (2.0 * math.pi) - math.pi)
            if not error <= self.params.tolerance_rad:
                return self.fail("VALVE_STUCK", f"the valve is seen at {math.degrees(angle):.0f} deg, "
                                                f"expected {math.degrees(self._expected):.0f} deg")
            objects(self.context)["valve"] = object_from_detection("valve", det, self.setup)
            self.feedback_message = "valve seen turned"
            return Status.SUCCESS
        if self.now_s() - self._start_s >= self.params.timeout_s:
            self.feedback_message = "valve not seen: the jaw's rotation is the evidence"
            return Status.SUCCESS
        return Status.RUNNING


class CalibrateCamera(ArmBehaviour):
    """The camera-to-arm calibration of eq. (12), ``^bM_c = ^bM_e (^cM_m ^mM_e)^-1``: with the arm held still
    (put it first where the camera sees the jaw marker clearly: ``move_joints: {pose: calibration}``), wait
    ``settle_s``, collect ``views`` jaw-marker detections, and ask the vehicle to compute the camera's pose
    in the arm base from them and the hall readings; the vehicle's visual servoing and every later object
    estimate (eq. 15) use it. Run it before ``detect_objects``. SUCCESS then; FAILURE ``NOT_DETECTED`` if
    fewer than ``views`` views arrive within ``timeout_s``, ``CALIBRATION_FAILED`` if the vehicle refuses.

    ``calibrate_camera: {views: 5}``
    """

    class Params(ArmParams):
        views: int = Field(default=5, ge=1, description="Jaw-marker views to average.")
        settle_s: float = Field(default=0.5, ge=0, description="Wait this long still before the first view "
                                "(s; the arm's last motion dies away).")
        timeout_s: float = Field(default=10.0, gt=0, description="Give up after this long (s).")

    def start(self) -> None:
        self._start_s = self.now_s()
        self._since_s = self._start_s + self.params.settle_s
        self._seen: list[float] = []

    def step(self, dt_s: float) -> Status:
        self.stop_arm()
        det = self.vehicle.perception.latest(DetectionKind.JAW_MARKER)
        if det is not None and det.t_s >= self._since_s and (not self._seen or det.t_s > self._seen[-1]):
            self._seen.append(det.t_s)
        if len(self._seen) >= self.params.views:
            try:
                T = self.vehicle.arm.calibrate_camera(self._since_s)
            except RuntimeError as exc:
                return self.fail("CALIBRATION_FAILED", str(exc))
            position_m = np.round(np.asarray(T)[:3, 3], 3).tolist()
            self.feedback_message = f"camera at {position_m} m in the arm base"
            return Status.SUCCESS
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("NOT_DETECTED", f"{len(self._seen)} of {self.params.views} jaw-marker views "
                                             f"within {self.params.timeout_s:g} s")
        self.feedback_message = f"{len(self._seen)}/{self.params.views} views"
        return Status.RUNNING


class SetDetectors(IauvBehaviour):
    """Switch detectors on or off (each costs time; the mission runs only those it needs). A detector not
    named is left as it is. Docked, the front camera is too close to the panel to detect it, so the
    intervention switches the panel detector off; the docking behaviours switch it on again. SUCCESS.

    ``set_detectors: {panel: false}``
    """

    class Params(ArmParams):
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
