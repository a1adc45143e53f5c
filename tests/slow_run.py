"""A recorded docking run in a child process, paced like a slow real-time run, for the tests that stop it
with a signal (SIGTERM, SIGINT, SIGKILL) and then read what it left in its log.

    proc = start_slow_run(tmp_path / "run.mcap")
    wait_for_tick(proc, 30)
    proc.kill()

Run as a script it takes the mission file and the log path, prints each written tick and exits 130 when
a stop signal interrupted the run.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"


def start_slow_run(log_path: Path, mission: Path = DOCK) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, str(Path(__file__).resolve()), str(mission), str(log_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)


def wait_for_tick(proc: subprocess.Popen, tick: int) -> None:
    for line in proc.stdout:
        if line.strip().isdigit() and int(line) >= tick:
            return
    raise AssertionError(f"the run ended before tick {tick}: {proc.stderr.read()}")


def kill_after_tick(log_path: Path, tick: int) -> int:
    """Start a slow run, SIGKILL it once it has written ``tick``; returns its exit code."""
    proc = start_slow_run(log_path)
    try:
        wait_for_tick(proc, tick)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    return proc.returncode


def main(mission: str, log_path: str) -> int:
    import numpy as np

    from iauv.executive.loader import load_mission
    from iauv.tools.recorder import RecordedRun
    from iauv.tools.simulated import make_stub_vehicle

    run = RecordedRun(load_mission(mission), make_stub_vehicle(1), np.random.default_rng([1, 1]), seed=1,
                      log_path=log_path, keep=False)

    def paced(info):   # a run paced like a slow real-time one, announcing each written tick
        print(info.tick, flush=True)
        time.sleep(0.005)

    run.runner.add_observer(paced)
    result = run.run(handle_signals=True)
    print("status", result.status, flush=True)
    return 130 if result.status == "INTERRUPTED" else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
