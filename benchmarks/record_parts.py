"""What each part of a recording costs inside a run: ``record_overhead_ratio`` taken apart.

    python benchmarks/record_parts.py [--repeats N]

Runs ``missions/dock.yaml`` (seed 1, modelled perception) unrecorded, recorded to a log as ``iauv run
--log`` records it, and recorded with one part of the recording switched off at a time, alternating the
kinds of run in one process; prints, for each kind, the fastest run's wall time over the fastest
unrecorded run's, and the minor page faults the process took during that run (docs/recording.md,
"Cost"). The parts are switched off on an assembled run, as a
measurement only: a log written with a part off is not a complete log.

- ``no file writes``: the sink's records are dropped instead of handed to the file;
- ``no truth``: no truth sample (the stub's ``truth()``, its JSON, the truth's Foxglove frames);
- ``constant truth``: ``truth()`` returns its first value (what the stub's own ``truth()`` costs);
- ``no estimate frames`` / ``no tree state`` / ``no log channel``: one Foxglove channel's work off;
- ``no Foxglove channels``: the recorder with its sink but without the Foxglove listener;
- ``capture only``: no sink, no Foxglove channels, no truth, nothing kept (what the recording proxies
  and the recorder's tree side cost);
- ``proxies only``: as ``capture only``, and the proxies record nothing (the forwarding alone).
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from iauv.executive.loader import load_mission
from iauv.tools.assembly import Run, RunSpec, assemble

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "dock.yaml"
SEED = 1


def _drop_writes(run: Run) -> None:
    sink = run.recorder.sink             # type: ignore[union-attr]
    sink._out.append = lambda parts, size: None


def _no_truth(run: Run) -> None:
    run.recorder._truth_fn = None        # type: ignore[union-attr]


def _constant_truth(run: Run) -> None:
    recorder = run.recorder
    assert recorder is not None and recorder._truth_fn is not None
    first = recorder._truth_fn()
    recorder._truth_fn = lambda: first


def _foxglove(run: Run) -> object:
    return run.recorder.listeners[0]     # type: ignore[union-attr]


def _no_listener(run: Run) -> None:
    run.recorder.listeners.clear()       # type: ignore[union-attr]


def _capture_only(run: Run) -> None:
    recorder = run.recorder
    assert recorder is not None
    recorder.sink = None
    recorder.listeners.clear()
    recorder._truth_fn = None
    recorder.keep = False


def _proxies_only(run: Run) -> None:
    _capture_only(run)
    recorder = run.recorder
    assert recorder is not None
    vehicle = recorder.vehicle
    vehicle.note = lambda *args: None          # type: ignore[method-assign]
    vehicle.output = lambda *args: None        # type: ignore[method-assign]
    recorder._flush = lambda *args, **kwargs: vehicle.new_segment()    # type: ignore[method-assign]


def _off(name: str) -> Callable[[Run], None]:
    def switch(run: Run) -> None:
        setattr(_foxglove(run), name, lambda *args: None)
    return switch


KINDS: dict[str, Callable[[Run], None] | None] = {
    "recorded": None,
    "no file writes": _drop_writes,
    "no truth": _no_truth,
    "constant truth": _constant_truth,
    "no estimate frames": _off("_estimate_frames"),
    "no tree state": _off("_tree_state"),
    "no log channel": _off("_logs"),
    "no Foxglove channels": _no_listener,
    "capture only": _capture_only,
    "proxies only": _proxies_only,
}


def fastest(timed: Callable[[Any], tuple[float, int]], kinds: Sequence[Any],
            repeats: int) -> dict[Any, tuple[float, int]]:
    """Each kind's fastest run of ``repeats``, the kinds alternating (after one warm-up run of each):
    ``{kind: (seconds, minor page faults of that run)}``; ``timed(kind)`` makes one run."""
    for kind in kinds:
        timed(kind)                      # warm caches and imports
    best = {kind: (float("inf"), 0) for kind in kinds}
    for _ in range(repeats):
        for kind in kinds:
            best[kind] = min(best[kind], timed(kind))
    return best


def timed_run(run: Run) -> tuple[float, int]:
    """Wall time of ``run.run()`` and the minor page faults the process took meanwhile."""
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    start = time.perf_counter()
    run.run()
    elapsed = time.perf_counter() - start
    return elapsed, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="runs of each kind (default 9)")
    args = parser.parse_args()
    mission = load_mission(MISSION)
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "parts.mcap"

        def timed(kind: str | None) -> tuple[float, int]:
            if kind is None:
                run = assemble(RunSpec(mission, seed=SEED, perception="model"))
            else:
                run = assemble(RunSpec(mission, seed=SEED, perception="model", log_path=log))
                switch = KINDS[kind]
                if switch is not None:
                    switch(run)
            return timed_run(run)

        best = fastest(timed, [None, *KINDS], args.repeats)
    plain, plain_faults = best[None]
    print(f"unrecorded dock run: {plain * 1e3:.1f} ms (fastest of {args.repeats}), "
          f"{plain_faults} minor page faults")
    print(f"{'recorded, but':24s}  ratio  minor faults in that run")
    for kind in KINDS:
        seconds, faults = best[kind]
        print(f"{kind:24s} {seconds / plain:6.3f}  {faults}")


if __name__ == "__main__":
    main()
