"""Recorder benchmark: what logging a run costs.

``record_overhead_ratio`` = wall time of a run of ``missions/dock.yaml`` on the stub vehicle (modelled
perception, seed 1) recorded to an MCAP log with ``iauv run --log``'s settings (a message and a flush
every tick, the truth once a second) / wall time of the same run unrecorded. Target: at most 1.30. Runs
alternate, seven of each after one of each to warm up, and the fastest of each kind is kept (the least
disturbed by other work on the machine).

``replay_ticks_per_s``: ticks per second of a replay of that log against the recorded inputs (no simulator).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from iauv.executive.loader import load_mission
from iauv.executive.runner import MissionRunner
from iauv.tools.recorder import RecordedRun
from iauv.tools.replay import replay
from iauv.tools.simulated import make_stub_vehicle

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "dock.yaml"
SEED = 1
REPEATS = 7


def _plain_s(mission) -> float:
    vehicle = make_stub_vehicle(SEED)
    runner = MissionRunner(mission, vehicle, np.random.default_rng([SEED, 1]), seed=SEED, simulation=vehicle)
    start = time.perf_counter()
    runner.run()
    return time.perf_counter() - start


def _logged_s(mission, path: Path) -> float:
    run = RecordedRun(mission, make_stub_vehicle(SEED), np.random.default_rng([SEED, 1]), seed=SEED,
                      log_path=path, keep=False)
    start = time.perf_counter()
    run.run()
    return time.perf_counter() - start


def record_overhead_ratio() -> float:
    mission = load_mission(MISSION)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.mcap"
        _plain_s(mission), _logged_s(mission, path)     # warm caches and imports
        plain, logged = [], []
        for _ in range(REPEATS):
            plain.append(_plain_s(mission))
            logged.append(_logged_s(mission, path))
    return min(logged) / min(plain)


def replay_ticks_per_s() -> float:
    mission = load_mission(MISSION)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.mcap"
        _logged_s(mission, path)
        best = float("inf")
        ticks = 0
        for _ in range(3):
            start = time.perf_counter()
            result = replay(path)
            best = min(best, time.perf_counter() - start)
            ticks = len(result.trace.ticks)
    return ticks / best


METRICS = {"record_overhead_ratio": record_overhead_ratio, "replay_ticks_per_s": replay_ticks_per_s}
