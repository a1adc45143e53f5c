"""Stub world throughput: simulated seconds per wall-clock second of the physics alone (thrusters, tank
current and jet, panel contact, dynamics, navigation sensors), on one core.

Two cases: free flight in front of the panel with the tank thruster on (one physics step per 0.02 s), and
docked, pushing at 35 N (contact sub-steps). The readings are drained every step as the stub vehicle
does. The best of a few repetitions is reported (the others include interference).
"""

from __future__ import annotations

import math
import time

import numpy as np

from iauv.vehicles.stub.config import load_stub_config
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import parse_scenario
from iauv.vehicles.stub.world import StubWorld

STEPS = 5000
REPEATS = 3
SCENARIO = "name: bench\ncurrents: {constant_ned_mps: [0.02, 0.0, 0.0], tank_thruster: {enabled: true}}\n"


def _rtf(start_in_panel_x_m: float, setpoints: list[float]) -> float:
    cfg = load_stub_config()
    best = 0.0
    for seed in range(REPEATS):
        scenario = parse_scenario(SCENARIO)
        T = scenario.T_world_panel()
        start = RigidBodyState.at(T[:3, :3] @ [start_in_panel_x_m, 0.0, 0.0] + T[:3, 3], 0.0)
        world = StubWorld(cfg, scenario, np.random.default_rng(seed), start=start)
        sp = np.array(setpoints)
        t0 = time.perf_counter()
        for _ in range(STEPS):
            world.step(sp)
            world.read_dvl()
            world.read_ahrs()
            world.read_depth()
            world.read_gps()
        wall = time.perf_counter() - t0
        best = max(best, STEPS * world.dt_s / wall)
    return best


def stub_world_rtf_free() -> float:
    return _rtf(-4.0, [0.05, 0.05, 0.0, 0.0, 0.02])


def stub_world_rtf_docked() -> float:
    push = math.sqrt(17.5 / 140.0)   # 35 N from the two surge thrusters
    return _rtf(load_stub_config().layout.docked_x_m, [push, push, 0.0, 0.0, 0.0])


METRICS = {
    "stub_world_rtf_free": stub_world_rtf_free,
    "stub_world_rtf_docked": stub_world_rtf_docked,
}
