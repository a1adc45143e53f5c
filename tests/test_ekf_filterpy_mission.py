"""The dock mission end to end with the navigation filter on filterpy's ExtendedKalmanFilter
(``implementation: filterpy`` in estimators/ekf.yaml), the library the filter is specified on."""

from __future__ import annotations

from pathlib import Path

from iauv.tools.assembly import RunSpec, assemble

ROOT = Path(__file__).resolve().parents[1]


def test_dock_mission_succeeds_with_the_filterpy_filter():
    seed = 3
    run = assemble(RunSpec(ROOT / "missions" / "dock.yaml", seed=seed, perception="model",
                           vehicle_options={"ekf_implementation": "filterpy"}))
    assert run.vehicle.stack.navigation.ekf.structured is False        # the reference path runs
    result = run.run()
    assert result.status == "SUCCESS", result.summary["failures"]
    assert result.summary["dockings"] and result.summary["world"]["docked"]
    assert result.summary["world"]["navigation"]["mapped"]
