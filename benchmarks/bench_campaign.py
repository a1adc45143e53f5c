"""Campaign throughput: ``campaign_runs_per_min``, docking trials (``missions/dock.yaml``, modelled
perception, still water and the tank current alternating) completed per minute by a campaign on 2 local
worker processes; ``campaign_scaling``, that rate on 2 workers divided by the rate on 1 worker (same seeds;
target >= 1.8 on a machine with 2 free cores).

Both rates are steady-state: runs completed after the first one, over the time from the first completed run
to the last, so the worker pool's start-up (a few seconds of imports per spawned process) is left out. A
campaign of N runs takes about that start-up plus N / rate.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from executive.campaign import CampaignSpec, run_campaign

ROOT = Path(__file__).resolve().parents[1]
SPEC = CampaignSpec(mission=str(ROOT / "missions/dock.yaml"),
                    scenarios=(str(ROOT / "vehicles/stub/scenarios/default.yaml"),
                               str(ROOT / "vehicles/stub/scenarios/tank_current.yaml")),
                    perception="model", first_seed=500)
RUNS = 24


def runs_per_min(workers: int, runs: int = RUNS) -> float:
    stamps: list[float] = []
    with tempfile.TemporaryDirectory() as out:
        run_campaign(SPEC, runs, out, workers=workers, progress=False, plots=False,
                     on_row=lambda row: stamps.append(time.perf_counter()))
    return 60.0 * (len(stamps) - 1) / (stamps[-1] - stamps[0])


def campaign_runs_per_min() -> float:
    return runs_per_min(2)


def campaign_scaling() -> float:
    return runs_per_min(2) / runs_per_min(1)


METRICS = {"campaign_runs_per_min": campaign_runs_per_min, "campaign_scaling": campaign_scaling}
