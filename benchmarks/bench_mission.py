"""Full-mission benchmark: the TRITON intervention (``missions/triton.yaml``) on the stub vehicle.

``mission_rtf_model`` and ``mission_rtf_images`` = simulated seconds of the whole mission (dock, turn the
valve, unplug, undock, move away, redock, plug, undock) per wall-clock second on one core, with the modelled
perception and with rendered images and the image detectors. Targets: at least 100 and at least 10. Only
the run is timed (building the vehicle and loading the mission are not). A run that fails still gives a
ratio, but the benchmark reports it as 0 so that a broken mission cannot look fast.

The figure is a steady-state one, as a campaign sees it (many runs in one process): one untimed run first
(the first run in a process loads the compiled kernels and fills caches: about 20 % slower: docs/results.md,
"Speed", has the command), then the fastest of ``REPEATS`` runs (``IMAGE_REPEATS`` with images), the one
least disturbed by other work on the machine. Every run is the same seed, so each is the same work.
"""

from __future__ import annotations

import time
from pathlib import Path

from iauv.executive.loader import load_mission
from iauv.tools.assembly import RunSpec, assemble

ROOT = Path(__file__).resolve().parent.parent
TRITON = ROOT / "missions" / "triton.yaml"
SEED = 1
REPEATS = 3
IMAGE_REPEATS = 2


def one_run_rtf(perception: str) -> float:
    runner = assemble(RunSpec(load_mission(TRITON), seed=SEED, perception=perception)).runner
    start = time.perf_counter()
    result = runner.run()
    wall_s = time.perf_counter() - start
    if not result.succeeded:
        return 0.0
    return float(result.summary["sim_time_s"]) / wall_s


def _rtf(perception: str, repeats: int) -> float:
    if one_run_rtf(perception) == 0.0:        # the untimed first run (see the module docstring)
        return 0.0
    return max(one_run_rtf(perception) for _ in range(repeats))


def mission_rtf_model() -> float:
    return _rtf("model", REPEATS)


def mission_rtf_images() -> float:
    return _rtf("images", IMAGE_REPEATS)


METRICS = {"mission_rtf_model": mission_rtf_model, "mission_rtf_images": mission_rtf_images}
