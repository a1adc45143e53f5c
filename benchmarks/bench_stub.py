"""Stub vehicle speed: ``stub_rtf``, simulated seconds per wall second of closed-loop station keeping and
transit (600 s simulated, modelled perception, the EKF-SLAM and the cascade controller running), on one
core. The process is pinned to one core for the measurement (where the OS allows it; the previous
affinity is restored afterwards), so the run does not migrate between cores. The run is made three times
(the same seed) and the fastest is reported: the other two include interference from other work on the
machine, as in the recorder benchmark."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator

import numpy as np

from iauv.tools.simulated import make_stub_vehicle
from iauv.vehicles.hal import MotionRequest, RequestKind, axes_mask
from iauv.vehicles.stub.scenario import load_scenario

SCENARIO = "vehicles/stub/scenarios/tank_current.yaml"


def run_station_keeping_and_transit(seed: int = 1, duration_s: float = 600.0, tick_s: float = 0.1,
                                    scenario: str | None = SCENARIO) -> tuple[float, float]:
    """Alternate 60 s legs between two waypoints 3 m apart, renewing a pose request every tick as a
    behaviour would. Returns (simulated seconds, wall seconds)."""
    vehicle = make_stub_vehicle(seed, load_scenario(scenario) if scenario else None)
    start = vehicle.navigation.estimate().position_m.copy()
    legs = [start, start + np.array([-3.0, 1.0, 0.5])]
    t0 = time.perf_counter()
    n = int(round(duration_s / tick_s))
    for k in range(n):
        target = legs[int(vehicle.clock.now_s() // 60.0) % 2]
        vehicle.motion.request(MotionRequest(
            kind=RequestKind.POSE, values=(target[0], target[1], target[2], 0.0, 0.0, 0.0),
            disable_axis=axes_mask("x", "y", "z", "yaw"), requester="bench", stamp_s=vehicle.clock.now_s()))
        vehicle.advance(tick_s)
        del k
    return vehicle.clock.now_s(), time.perf_counter() - t0


REPEATS = 3


@contextlib.contextmanager
def one_core() -> Iterator[None]:
    """Run the body pinned to one of the cores this process may use (Linux; elsewhere, unpinned)."""
    if not hasattr(os, "sched_getaffinity"):
        yield
        return
    allowed = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {max(allowed)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, allowed)


def stub_rtf() -> float:
    with one_core():
        runs = [run_station_keeping_and_transit() for _ in range(REPEATS)]
    return max(sim_s / wall_s for sim_s, wall_s in runs)


METRICS = {"stub_rtf": stub_rtf}
