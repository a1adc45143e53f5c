"""What handing the log to another process could save: a measurement for the design of a log writer process.

    python benchmarks/record_handoff.py [--repeats N]

Runs ``missions/dock.yaml`` (seed 1, modelled perception) unrecorded, recorded as ``iauv run --log``
records it, and recorded with the recorder's sink replaced by a *handoff*: each message's JSON copied,
with its length, into a buffer shared with another process (a file mapped by both), the Foxglove channels
off, as the run's side of a writer process would be. Three kinds of handoff: nobody reading the buffer;
a reader process on the other core that parses each message and does about 10 us of Python work on it,
not waited for at the end; the same reader waited for at the end (the run's log is not complete before
its writer has drained the buffer). Prints each kind's fastest run over the fastest unrecorded one
(docs/recording.md, "Cost"). A prototype for measurement only: no file is written, nothing is kept.
"""

from __future__ import annotations

import argparse
import mmap
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from record_parts import fastest, timed_run

from iauv.executive.loader import load_mission
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.recorder import _json

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "dock.yaml"
SEED = 1
BUFFER_BYTES = 16 << 20
_HEAD = struct.Struct("<QQ")           # bytes written so far (the run's), the run is over (1)
_LENGTH = struct.Struct("<I")
_START = 64

# The reader: poll the buffer every 0.5 ms, parse each message, do a little work on it.
READER = """
import mmap, os, struct, sys, time
import orjson
head, length = struct.Struct("<QQ"), struct.Struct("<I")
buf = mmap.mmap(os.open(sys.argv[1], os.O_RDWR), 0)
at = int(sys.argv[2])
while True:
    written, over = head.unpack_from(buf, 0)
    if at >= written:
        if over:
            break
        time.sleep(0.0005)
        continue
    (n,) = length.unpack_from(buf, at)
    orjson.loads(bytes(buf[at + 4:at + 4 + n]))
    s = 0.0
    for k in range(200):
        s += k * 1.5
    at += 4 + n
"""


class Handoff:
    """The run's side: the recorder's sink interface, each message's JSON copied into the shared buffer."""

    def __init__(self, folder: str, reader: bool) -> None:
        path = os.path.join(folder, "handoff.bin")
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_TRUNC)
        os.ftruncate(fd, BUFFER_BYTES)
        self.buf = mmap.mmap(fd, BUFFER_BYTES)
        os.close(fd)
        self.buf[:] = bytes(BUFFER_BYTES)         # the pages made writable before the run
        self.at = _START
        _HEAD.pack_into(self.buf, 0, self.at, 0)
        self.reader = subprocess.Popen([sys.executable, "-c", READER, path, str(_START)]) if reader else None
        if self.reader is not None:
            time.sleep(0.5)                       # its imports, before the run starts
        self.wait_at_close = False

    def write(self, topic: str, t_s: float, message: Any) -> None:
        data = message if type(message) is bytes else _json(message)
        n, at = len(data), self.at
        _LENGTH.pack_into(self.buf, at, n)
        self.buf[at + 4:at + 4 + n] = data
        self.at = at + 4 + n

    def end_segment(self) -> None:
        _HEAD.pack_into(self.buf, 0, self.at, 0)  # published: the reader may take it

    def flush(self) -> None:
        pass

    def metadata(self, name: str, data: Any) -> None:
        pass

    def close(self) -> None:
        _HEAD.pack_into(self.buf, 0, self.at, 1)
        if self.reader is not None and self.wait_at_close:
            self.reader.wait()

    def finish(self) -> None:
        """After the timed run: the reader ended, the buffer released."""
        if self.reader is not None:
            self.reader.wait()
        self.buf.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="runs of each kind (default 7)")
    args = parser.parse_args()
    mission = load_mission(MISSION)
    kinds = ("unrecorded", "recorded", "handoff, no reader", "handoff, reader not waited for",
             "handoff, reader waited for")
    with tempfile.TemporaryDirectory() as folder:

        def timed(kind: str) -> tuple[float, int]:
            handoff = None
            if kind == "unrecorded":
                run = assemble(RunSpec(mission, seed=SEED, perception="model"))
            else:
                run = assemble(RunSpec(mission, seed=SEED, perception="model",
                                       log_path=Path(folder) / "run.mcap"))
                if kind != "recorded":
                    assert run.recorder is not None
                    handoff = Handoff(folder, reader="no reader" not in kind)
                    handoff.wait_at_close = kind.endswith("waited for") and "not" not in kind
                    run.recorder.sink = handoff       # type: ignore[assignment]
                    run.recorder.listeners.clear()
            result = timed_run(run)
            if handoff is not None:
                handoff.finish()
            return result

        best = fastest(timed, kinds, args.repeats)
    plain = best["unrecorded"][0]
    print(f"unrecorded dock run: {plain * 1e3:.1f} ms (fastest of {args.repeats})")
    for kind in kinds[1:]:
        print(f"{kind:32s} {best[kind][0] / plain:6.3f}")


if __name__ == "__main__":
    main()
