"""Recorder benchmark: what logging a run costs.

``record_overhead_ratio`` = wall time of a run of ``missions/dock.yaml`` on the stub vehicle (modelled
perception, seed 1) recorded to an MCAP log with ``iauv run --log``'s settings (a message and a flush
every tick, the truth once a second) / wall time of the same run unrecorded. Target: at most 1.30. Runs
alternate, seven of each after one of each to warm up, and the fastest of each kind is kept (the least
disturbed by other work on the machine).

The recorded runs carry the Foxglove channels (``tools/foxglove_channels.py``) as every ``--log`` does;
with modelled perception there are no images. ``record_overhead_ratio_images`` is the same ratio for
``--perception images`` (the cameras rendered, the detectors on the images) with the images written at
the default rate (JPEG, 2 Hz per camera); three alternating runs of each, as such a run takes seconds.

What is timed, for both kinds of run: ``run()`` of a run already assembled, from the first tick to the
end of the run. For a recorded run that is the log's header (metadata and tree), every segment (the
recording proxies' captures and encodings, the tree side, the truth once a second, the JSON text, the
Foxglove channels, the MCAP records and one write to the file per segment) and the end segment with the
file's summary and footer, closed: the run is not finished before its log is. Not timed, for either
kind: loading the mission and building the vehicle, the runner and its observers (:func:`iauv.tools.
assembly.assemble`); for a recorded run that also opens the file and builds the Foxglove channels'
fixed state (configurations, schemas, the fixed mounts' message), setup a plain run does not have.
CPU time (``time.process_time``) is the steadier figure on a shared machine for A/B comparisons; the
ratio reported here is wall time, as a user sees it.

``record_capture_ratio``: the same ratio for a run recorded in memory only (``RunSpec(keep_trace=True)``,
as the pytest plugin records): the capture replay needs, without the file and the Foxglove channels. It
is the part of ``record_overhead_ratio`` that has to stay in the run (docs/recording.md, "Cost").

``replay_ticks_per_s``: ticks per second of a replay of that log against the recorded inputs (no simulator).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from iauv.executive.loader import load_mission
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.replay import replay

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "dock.yaml"
SEED = 1
REPEATS = 7


IMAGE_REPEATS = 3


def _plain_s(mission, perception: str = "model") -> float:
    runner = assemble(RunSpec(mission, seed=SEED, perception=perception)).runner
    start = time.perf_counter()
    runner.run()
    return time.perf_counter() - start


def _logged_s(mission, path: Path, perception: str = "model") -> float:
    run = assemble(RunSpec(mission, seed=SEED, perception=perception, log_path=path))
    start = time.perf_counter()
    run.run()
    return time.perf_counter() - start


def _captured_s(mission) -> float:
    run = assemble(RunSpec(mission, seed=SEED, perception="model", keep_trace=True))
    start = time.perf_counter()
    run.run()
    return time.perf_counter() - start


def record_capture_ratio() -> float:
    mission = load_mission(MISSION)
    _plain_s(mission), _captured_s(mission)                 # warm caches and imports
    plain, captured = [], []
    for _ in range(REPEATS):
        plain.append(_plain_s(mission))
        captured.append(_captured_s(mission))
    return min(captured) / min(plain)


def _ratio(perception: str, repeats: int) -> float:
    mission = load_mission(MISSION)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.mcap"
        _plain_s(mission, perception), _logged_s(mission, path, perception)     # warm caches and imports
        plain, logged = [], []
        for _ in range(repeats):
            plain.append(_plain_s(mission, perception))
            logged.append(_logged_s(mission, path, perception))
    return min(logged) / min(plain)


def record_overhead_ratio() -> float:
    return _ratio("model", REPEATS)


def record_overhead_ratio_images() -> float:
    return _ratio("images", IMAGE_REPEATS)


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


METRICS = {"record_overhead_ratio": record_overhead_ratio,
           "record_overhead_ratio_images": record_overhead_ratio_images,
           "record_capture_ratio": record_capture_ratio,
           "replay_ticks_per_s": replay_ticks_per_s}
