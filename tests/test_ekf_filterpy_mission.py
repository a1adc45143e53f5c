"""The dock mission end to end with the navigation filter on filterpy's ExtendedKalmanFilter
(``implementation: filterpy`` in estimators/ekf.yaml), the library the filter is specified on."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from iauv.executive.loader import load_mission
from iauv.executive.runner import MissionRunner
from iauv.tools.simulated import make_stub_vehicle

ROOT = Path(__file__).resolve().parents[1]


def test_dock_mission_succeeds_with_the_filterpy_filter():
    seed = 3
    vehicle = make_stub_vehicle(seed, perception="model", ekf_implementation="filterpy")
    assert vehicle.stack.navigation.ekf.structured is False        # the reference path runs
    result = MissionRunner(load_mission(ROOT / "missions" / "dock.yaml"), vehicle,
                           np.random.default_rng([seed, 1]), seed=seed, simulation=vehicle).run()
    assert result.status == "SUCCESS", result.summary["failures"]
    assert result.summary["dockings"] and result.summary["world"]["docked"]
    assert result.summary["world"]["navigation"]["mapped"]
