"""Regenerate the checked-in logs of this folder (run from the repository root):

    python tests/data/logs/regenerate.py

``dock_homing_blackout.mcap``: missions/dock.yaml with ``attempts: 1``, seed 1, the scenario
``homing_blackout.yaml`` (front camera dark from one second into homing): a failing run (PANEL_LOST).
tests/test_replay.py replays it with verification, so regenerate it when a change to the behaviours or the
executive changes what the tree decides on the same inputs (and say so in the commit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from iauv.executive.loader import load_mission
from iauv.tools.recorder import RecordedRun
from iauv.tools.simulated import make_stub_vehicle

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]


def dock_homing_blackout(path: Path = HERE / "dock_homing_blackout.mcap") -> str:
    seed = 1
    scenario = HERE / "homing_blackout.yaml"
    mission = load_mission(ROOT / "missions" / "dock.yaml", {"attempts": 1})
    run = RecordedRun(mission, make_stub_vehicle(seed, scenario), np.random.default_rng([seed, 1]), seed=seed,
                      log_path=path, scenario_path=scenario.relative_to(ROOT), keep=False,
                      options={"perception": "model"})
    return run.run().status


if __name__ == "__main__":
    print(dock_homing_blackout())
