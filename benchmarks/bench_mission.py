"""Full-mission benchmark: the TRITON intervention (``missions/triton.yaml``) on the stub vehicle.

``mission_rtf_model`` and ``mission_rtf_images`` = simulated seconds of the whole mission (dock, turn the
valve, unplug, undock, move away, redock, plug, undock) per wall-clock second on one core, with the modelled
perception and with rendered images and the image detectors. Targets: at least 100 and at least 10. Only
the run is timed (building the vehicle and loading the mission are not). A run that fails still gives a
ratio, but the benchmark reports it as 0 so that a broken mission cannot look fast.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

import iauv.behaviours.manipulation  # noqa: F401  (registers the manipulation behaviours)
from iauv.executive.loader import load_mission
from iauv.executive.runner import MissionRunner
from iauv.tools.simulated import make_stub_vehicle

ROOT = Path(__file__).resolve().parent.parent
TRITON = ROOT / "missions" / "triton.yaml"
SEED = 1


def _rtf(perception: str) -> float:
    vehicle = make_stub_vehicle(SEED, None, perception=perception)
    runner = MissionRunner(load_mission(TRITON), vehicle, np.random.default_rng([SEED, 1]), seed=SEED,
                           simulation=vehicle)
    start = time.perf_counter()
    result = runner.run()
    wall_s = time.perf_counter() - start
    if not result.succeeded:
        return 0.0
    return float(result.summary["sim_time_s"]) / wall_s


def mission_rtf_model() -> float:
    return _rtf("model")


def mission_rtf_images() -> float:
    return _rtf("images")


METRICS = {"mission_rtf_model": mission_rtf_model, "mission_rtf_images": mission_rtf_images}
