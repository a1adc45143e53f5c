"""Campaign throughput: ``campaign_runs_per_min``, docking trials (``missions/dock.yaml``, modelled
perception, still water and the tank current alternating) completed per minute by a campaign on 2 local
worker processes; ``campaign_scaling``, that rate on 2 workers divided by the rate on 1 worker (same seeds;
target >= 1.8 on a machine with 2 free cores).

Both rates are steady-state: the runs completed in the second half of the campaign, over the time they
took, so the worker pool's start-up is left out. (A spawned worker spends a few seconds on its imports and
the second one may start producing rows a second or two after the first: with a docking run now taking
about 0.1 s of one core, timing from the first completed run would count that ramp against the 2-worker
rate.) A campaign of N runs takes about that start-up plus N / rate.

``campaign_scaling`` is the best of three 2-worker rates over the best of three 1-worker rates, measured
alternately: the least disturbed campaign of each kind, as in the recorder benchmark (from single
campaigns it read anywhere from 1.9 to 3.3 on a 2-core machine whose speed varies by a quarter from one
campaign to the next). It can exceed 2 for a reason of its own: a 1-worker campaign runs its trials in the
calling process (no pool), where they took 10-24 % longer than the same trials in a spawned worker, and
where the handling of each row (about 6 ms) is not overlapped with the next trial.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from iauv.tools.campaign import CampaignSpec, run_campaign

ROOT = Path(__file__).resolve().parents[1]
SPEC = CampaignSpec(mission=str(ROOT / "missions/dock.yaml"),
                    scenarios=(str(ROOT / "vehicles/stub/scenarios/default.yaml"),
                               str(ROOT / "vehicles/stub/scenarios/tank_current.yaml")),
                    perception="model", first_seed=500)
RUNS = 64


def runs_per_min(workers: int, runs: int = RUNS) -> float:
    stamps: list[float] = []
    with tempfile.TemporaryDirectory() as out:
        run_campaign(SPEC, runs, out, workers=workers, progress=False, plots=False,
                     on_row=lambda row: stamps.append(time.perf_counter()))
    half = len(stamps) // 2
    return 60.0 * (len(stamps) - 1 - half) / (stamps[-1] - stamps[half])


def campaign_runs_per_min() -> float:
    return runs_per_min(2)


SCALING_REPEATS = 3


def campaign_scaling() -> float:
    two, one = [], []
    for _ in range(SCALING_REPEATS):
        two.append(runs_per_min(2))
        one.append(runs_per_min(1))
    return max(two) / max(one)


METRICS = {"campaign_runs_per_min": campaign_runs_per_min, "campaign_scaling": campaign_scaling}
