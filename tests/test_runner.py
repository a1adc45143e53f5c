"""The mission runner: ticking on the simulated clock, mission timeout, watchdogs, safe stop, observers,
isolation of two runs, and the run summary."""

from __future__ import annotations

import numpy as np
import pytest

from executive.loader import parse_mission
from executive.runner import MissionRunner
from vehicles.hal import ArmState, Event, MotionRequest, NavigationEstimate, VehicleEvent


class FakeClock:
    def __init__(self) -> None:
        self.t_s = 0.0

    def now_s(self) -> float:
        return self.t_s


class FakeNavigation:
    def __init__(self, vehicle: FakeVehicle) -> None:
        self.vehicle = vehicle

    def estimate(self) -> NavigationEstimate:
        v = self.vehicle
        stamp = v.clock.t_s if v.nav_frozen_at_s is None else v.nav_frozen_at_s
        return NavigationEstimate(
            t_s=stamp, position_m=np.array([0.0, 0.0, v.depth_m]), rpy_rad=np.zeros(3),
            velocity_mps=np.zeros(3), angular_velocity_radps=np.zeros(3),
            position_covariance=np.eye(3) * 0.01, velocity_covariance=np.eye(3) * 1e-4)


class FakePerception:
    def __init__(self) -> None:
        self.detections = {}

    def latest(self, kind):
        return self.detections.get(kind)

    def enable(self, kind, enabled):
        pass


class FakeMotion:
    def __init__(self) -> None:
        self.requests: list[MotionRequest] = []

    def request(self, request: MotionRequest) -> None:
        self.requests.append(request)

    def cancel(self, requester: str) -> None:
        self.requests = [r for r in self.requests if r.requester != requester]

    def active_requests(self) -> list[MotionRequest]:
        return list(self.requests)


class FakeArm:
    def state(self) -> ArmState:
        return ArmState(t_s=0.0, joint_positions_rad=np.zeros(4), hall_positions_rad=np.zeros(4),
                        initialised=False, jaw_closed=False, at_limits=(False,) * 4)

    def request_joint_velocities(self, qdot_radps, requester):
        pass

    def set_jaw(self, closed):
        pass

    def set_zero(self):
        pass


class FakeVehicle:
    """A test double of the hardware boundary: a clock that advances, a fixed navigation estimate."""

    def __init__(self, depth_m: float = 5.0) -> None:
        self.clock = FakeClock()
        self.navigation = FakeNavigation(self)
        self.perception = FakePerception()
        self.motion = FakeMotion()
        self.arm = FakeArm()
        self.depth_m = depth_m
        self.nav_frozen_at_s: float | None = None
        self.pending_events: list[Event] = []
        self.scheduled: list[tuple[float, str, object]] = []   # (t_s, attribute, value) changes
        self.is_docked = False
        self.safe_stops = 0
        self.surfaces = 0
        self.advanced_s = 0.0

    def events(self) -> list[Event]:
        out, self.pending_events = self.pending_events, []
        return out

    def docked(self) -> bool:
        return self.is_docked

    def advance(self, dt_s: float) -> None:
        self.clock.t_s += dt_s
        self.advanced_s += dt_s
        for item in [s for s in self.scheduled if s[0] <= self.clock.t_s + 1e-9]:
            self.scheduled.remove(item)
            if item[1] == "event":
                self.pending_events.append(Event(VehicleEvent.FAULT, self.clock.t_s, str(item[2])))
            else:
                setattr(self, item[1], item[2])

    def truth(self) -> dict:
        return {"docked": self.is_docked, "depth_m": self.depth_m}

    def safe_stop(self) -> None:
        self.safe_stops += 1
        self.motion.requests.clear()

    def surface(self) -> None:
        self.surfaces += 1
