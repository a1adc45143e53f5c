"""No decision reads the simulator's truth: the full bundled mission (missions/triton.yaml, modelled
perception) succeeds on a simulation whose every ``truth()`` raises while the mission runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from iauv.executive.loader import load_mission
from iauv.executive.runner import MissionRunner
from iauv.tools.simulated import make_stub_vehicle

ROOT = Path(__file__).resolve().parent.parent
TRITON = ROOT / "missions" / "triton.yaml"


class TruthRead(AssertionError):
    """Something read the simulator's truth during the run."""


def forbid_truth(*objects: object) -> None:
    """Replace ``truth()`` of each object by one that raises."""

    def raising(*_args: object, **_kwargs: object) -> dict:
        raise TruthRead("truth() was called during the run")

    for obj in objects:
        obj.truth = raising  # type: ignore[attr-defined]


@pytest.mark.parametrize("seed", [3])
def test_the_full_mission_succeeds_when_every_truth_raises(seed):
    vehicle = make_stub_vehicle(seed, perception="model")
    devices = vehicle.devices
    forbid_truth(vehicle, devices, devices.world, devices.intervention)
    runner = MissionRunner(load_mission(TRITON), vehicle, np.random.default_rng([seed, 1]), seed=seed,
                           simulation=vehicle, report_truth=False)
    result = runner.run()
    assert result.status == "SUCCESS", result.summary["failures"]
    assert len(result.summary["dockings"]) >= 2          # docked, undocked, redocked
    # The outcome, read from the simulation's state directly (truth() is still forbidden).
    iv = devices.intervention
    valve = devices.config.panel.valve
    assert abs(iv.valve_angle_rad - valve.initial_angle_rad) >= abs(valve.turn_angle_rad) - np.radians(2.0)
    assert iv.connector_state == "plugged"
