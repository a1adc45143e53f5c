"""Searching for a panel that is not in the front camera's view: the two motions a search pattern in a
mission is made of (``missions/lib/docking.yaml``, subtree ``dock``, step "Find the panel").

The paper starts every docking with the panel in view ("it is assumed to have reached the panel vicinity
by acoustic means", Palomeras et al., IROS 2014, sec. I). A vehicle placed anywhere in the tank may face
away from it or be beyond the camera's range. A search pattern, written in YAML from these leaves and
``map_panel``, turns in place looking around, then widens: it goes to a look-out point near where the
panel was deployed (a survey position the mission is given, as an acoustic fix or a deployment log would
give it; never the simulator's truth) and looks around from there.

- ``turn_by``: turn in place by ``angle_rad`` from the heading at its start, holding position and depth.
- ``go_near``: go to ``standoff_m`` from a world point, on the straight line from where the vehicle is,
  facing the point; the point's depth is held.
- ``forget_panel``: unmap the panel, so that a search maps it afresh: for a map made from a poor view,
  whose panel is not where the vehicle then looks for it (``face_panel`` fails ``PANEL_LOST`` after the
  approach).

    sequence:
      - go_near: {position_ned_m: [6.0, 0.0, 3.0], standoff_m: 4.0}
      - retry: {attempts: 8, child: {sequence: [{turn_by: {angle_rad: 0.785}}, {map_panel: {timeout_s: 3}}]}}
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status
from pydantic import Field

from iauv.behaviours.base import IauvBehaviour
from iauv.behaviours.docking import VehicleBehaviour, _Params
from iauv.geometry import wrap_angle
from iauv.vehicles.hal import DetectionKind, RequestKind


class TurnBy(VehicleBehaviour):
    """Turn in place by ``angle_rad`` (positive: to starboard) from the heading at the start, holding the
    position and depth there, with the front camera on. SUCCESS within ``tolerance_rad``; FAILURE
    ``TURN_TIMEOUT`` after ``timeout_s``."""

    class Params(_Params):
        angle_rad: float = Field(description="Turn from the heading at the start (rad, positive: starboard).")
        tolerance_rad: float = Field(default=0.1, gt=0, description="Heading tolerance (rad).")
        timeout_s: float = Field(default=20.0, gt=0, description="Give up after this long (s).")

    def initialise(self) -> None:
        self.vehicle.perception.enable(DetectionKind.PANEL, True)
        est = self.vehicle.navigation.estimate()
        self._hold = {"x": est.position_m[0], "y": est.position_m[1], "z": est.position_m[2],
                      "yaw": wrap_angle(est.yaw_rad + self.params.angle_rad)}
        self._start_s = self.now_s()

    def update(self) -> Status:
        est = self.vehicle.navigation.estimate()
        error = abs(wrap_angle(self._hold["yaw"] - est.yaw_rad))
        if error <= self.params.tolerance_rad:
            return Status.SUCCESS
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("TURN_TIMEOUT", f"still {math.degrees(error):.0f} deg from the heading")
        self.send(RequestKind.POSE, self._hold)
        self.feedback_message = f"turning, {math.degrees(error):.0f} deg to go"
        return Status.RUNNING


class GoNear(VehicleBehaviour):
    """Go to ``standoff_m`` from the world point ``position_ned_m`` (on the line from the vehicle's position
    at the start, at the point's depth), facing the point, with the front camera on. SUCCESS within
    ``tolerance_m``; FAILURE ``GO_NEAR_TIMEOUT`` after ``timeout_s``. Already nearer than the standoff: it
    turns to face the point where it is."""

    class Params(_Params):
        position_ned_m: list[float] = Field(min_length=3, max_length=3,
                                            description="The world point to go near (NED, m).")
        standoff_m: float = Field(default=4.0, ge=0, description="Distance to keep from it (m).")
        tolerance_m: float = Field(default=0.5, gt=0, description="Position tolerance (m).")
        timeout_s: float = Field(default=90.0, gt=0, description="Give up after this long (s).")

    def initialise(self) -> None:
        self.vehicle.perception.enable(DetectionKind.PANEL, True)
        est = self.vehicle.navigation.estimate()
        point = np.asarray(self.params.position_ned_m, dtype=float)
        here = np.asarray(est.position_m, dtype=float)
        d = point[:2] - here[:2]
        distance = float(np.hypot(d[0], d[1]))
        yaw = math.atan2(d[1], d[0]) if distance > 1e-6 else est.yaw_rad
        keep = min(distance, self.params.standoff_m)
        xy = point[:2] - keep * np.array([math.cos(yaw), math.sin(yaw)])
        self._target = {"x": float(xy[0]), "y": float(xy[1]), "z": float(point[2]), "yaw": yaw}
        self._start_s = self.now_s()

    def update(self) -> Status:
        est = self.vehicle.navigation.estimate()
        t = self._target
        distance_m = float(np.linalg.norm(np.array([t["x"], t["y"], t["z"]]) - est.position_m))
        if distance_m < self.params.tolerance_m and abs(wrap_angle(t["yaw"] - est.yaw_rad)) < 0.2:
            return Status.SUCCESS
        if self.now_s() - self._start_s > self.params.timeout_s:
            return self.fail("GO_NEAR_TIMEOUT", f"{distance_m:.1f} m short")
        self.send(RequestKind.POSE, t)
        self.feedback_message = f"{distance_m:.1f} m to the look-out point"
        return Status.RUNNING


class ForgetPanel(IauvBehaviour):
    """Unmap the panel: the EKF-SLAM drops its landmark, and the next detection maps it afresh (run a search
    or ``map_panel`` after it). For a map that is wrong: the panel is not where the map says, so the
    vehicle does not see it where it turns to look. SUCCESS at once; FAILURE ``NOT_SUPPORTED`` on a vehicle
    whose navigator cannot unmap it (over ROS in cola2 mode, when nothing serves iauv's unmapping
    request). It moves nothing (no motion request to cancel)."""

    def update(self) -> Status:
        try:
            self.vehicle.navigation.forget_panel()
        except NotImplementedError as exc:
            return self.fail("NOT_SUPPORTED", str(exc))
        self.feedback_message = "panel unmapped"
        return Status.SUCCESS
