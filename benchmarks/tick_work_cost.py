"""What a little work every tick costs inside a run, against the same work timed alone.

    python benchmarks/tick_work_cost.py [--repeats N]

Runs ``missions/dock.yaml`` (seed 1, modelled perception, unrecorded) with an observer that does one piece
of work after every tick, and without; prints, for each piece, its cost timed alone (a loop of 10,000)
and what it added to the run per tick (the fastest run of each kind, the kinds alternating). The pieces:
``writev`` hands 2 kB to a file in one system call, ``arithmetic`` adds integers in a Python loop,
``encode`` builds a small dict of lists and encodes it with orjson (docs/recording.md, "Cost").
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import orjson
from record_parts import fastest, timed_run

from iauv.executive.loader import load_mission
from iauv.tools.assembly import RunSpec, assemble

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "dock.yaml"
SEED = 1
_PARTS = [b"x" * 2000, b"y" * 40]


def pieces(fd: int) -> dict[str, Callable[[], Any]]:
    def writev() -> None:
        os.writev(fd, _PARTS)

    def arithmetic() -> None:
        s = 0
        for i in range(400):
            s += i

    def encode() -> None:
        orjson.dumps({"a": list(range(50)), "b": [float(i) * 1.1 for i in range(60)], "c": {"x": [1.5] * 20}})

    return {"writev": writev, "arithmetic": arithmetic, "encode": encode}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="runs of each kind (default 9)")
    args = parser.parse_args()
    mission = load_mission(MISSION)
    with tempfile.TemporaryDirectory() as folder:
        fd = os.open(os.path.join(folder, "work.bin"), os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        work = pieces(fd)
        ticks = []

        def timed(kind: str | None) -> tuple[float, int]:
            run = assemble(RunSpec(mission, seed=SEED, perception="model"))
            if kind is not None:
                piece = work[kind]
                run.runner.add_observer(lambda info: piece())
            result = timed_run(run)
            ticks.append(run.runner.ticks)
            return result

        best = fastest(timed, [None, *work], args.repeats)
        alone = {}
        for name, piece in work.items():
            start = time.perf_counter()
            for _ in range(10_000):
                piece()
            alone[name] = (time.perf_counter() - start) / 10_000
        os.close(fd)
    plain = best[None][0]
    n = max(ticks)
    print(f"unrecorded dock run: {plain * 1e3:.1f} ms, {n} ticks (fastest of {args.repeats})")
    print(f"{'piece':12s} {'alone (us)':>10s} {'in the run, per tick (us)':>26s}")
    for name in work:
        print(f"{name:12s} {alone[name] * 1e6:10.1f} {(best[name][0] - plain) / n * 1e6:26.1f}")


if __name__ == "__main__":
    main()
