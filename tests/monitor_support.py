"""Shared by the monitor's tests: the node statuses ``iauv replay --timeline`` prints up to a time, where
the system's Chromium is, and an ``iauv`` command run as a child process."""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

import pytest

from iauv.tools import cli

ROOT = Path(__file__).resolve().parents[1]
LOG = ROOT / "tests" / "data" / "logs" / "dock_homing_blackout.mcap"
DOCK = ROOT / "missions" / "dock.yaml"
_LINE = re.compile(r"^\s*(\d+\.\d) s     (.+): (RUNNING|SUCCESS|FAILURE|HALTED|INVALID)$")


def timeline_statuses(log: Path, capsys: pytest.CaptureFixture[str], at_s: float) -> dict[str, str]:
    """Each node path's last status printed by ``iauv replay LOG --timeline`` at or before ``at_s``."""
    assert cli.main(["replay", str(log), "--timeline"]) == 0
    out: dict[str, str] = {}
    for line in capsys.readouterr().out.splitlines():
        match = _LINE.match(line)
        if match and float(match.group(1)) <= at_s:
            out[match.group(2)] = match.group(3)
    return out


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


class Child:
    """``iauv ARGS`` as a child process; ``url()`` waits for the monitor's address on its stderr."""

    def __init__(self, args: Sequence[str]) -> None:
        code = "import sys; from iauv.tools.cli import main; sys.exit(main(sys.argv[1:]))"
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        self.proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.stderr.append(line)
            self.lines.put(line)

    def url(self, timeout_s: float = 120.0) -> str:
        while True:
            try:
                line = self.lines.get(timeout=timeout_s)
            except queue.Empty:
                raise AssertionError(f"no monitor address; stderr: {''.join(self.stderr)}") from None
            match = re.search(r"iauv monitor: (http://\S+)", line)
            if match:
                return match.group(1)

    def wait(self, timeout_s: float = 300.0) -> int:
        return self.proc.wait(timeout=timeout_s)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)       # iauv monitor stops serving on Ctrl-C
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(timeout=5)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()


def figures_dir() -> Path | None:
    """Where to save the page's screenshots: ``IAUV_FIGURES`` if set (docs/monitor.md regenerates its
    figures with ``IAUV_FIGURES=docs/figures``), else nowhere."""
    folder = os.environ.get("IAUV_FIGURES")
    return Path(folder) if folder else None
