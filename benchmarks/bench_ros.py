"""The dock mission over ROS 1: ``iauv run missions/dock.yaml --vehicle ros`` against ``iauv sim --ros``
through a real ``roscore`` (started here on 127.0.0.1 with a free port, stopped at the end), in both modes.

``ros_mission_rtf`` (cola2 mode) and ``ros_mission_rtf_devices`` (devices mode: iauv's vehicle stack in the
executive over the stub's raw sensor topics) = simulated seconds of the mission per wall-clock second, the
served stub publishing ``/clock`` at ``--rate`` :data:`RATE` (modelled perception, seed 1). Target: at least
5. The stub and the executive are two processes, so this uses up to two cores. Only the run is timed (the
runner's own ``wall_time_s``: not the processes' start-up). A run that fails reports 0, so that a broken
mission cannot look fast. Without ROS installed the benchmark reports 0 and says why on stderr.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from iauv.ros.messages import INSTALL_HINT, require_ros, ros_available

ROOT = Path(__file__).resolve().parent.parent
DOCK = ROOT / "missions" / "dock.yaml"
RATE = 20.0          # asked of the served stub; the ratio reported is what the run achieved
IAUV = "import sys; from iauv.tools.cli import main; sys.exit(main())"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGINT, signal.SIGKILL):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=15)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    proc.wait()


def mission_rtf(mode: str) -> float:
    if not ros_available():
        print(f"ros_mission_rtf ({mode}): {INSTALL_HINT}", file=sys.stderr)
        return 0.0
    rosgraph = require_ros().rosgraph
    with tempfile.TemporaryDirectory() as tmp:
        port = _free_port()
        env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOME=tmp)
        env.pop("ROS_HOSTNAME", None)
        spawn = {"env": env, "cwd": ROOT, "start_new_session": True, "stdout": subprocess.DEVNULL,
                 "stderr": subprocess.DEVNULL}
        core = subprocess.Popen(["roscore", "-p", str(port)], **spawn)
        stub = None
        try:
            deadline = time.monotonic() + 60
            while not rosgraph.is_master_online(env["ROS_MASTER_URI"]) and time.monotonic() < deadline:
                time.sleep(0.2)
            stub = subprocess.Popen([sys.executable, "-c", IAUV, "sim", "--ros", "--ros-mode", mode, "--rate",
                                     str(RATE), "--seed", "1", "--perception", "model"], **spawn)
            out = Path(tmp) / "summary.json"
            subprocess.run([sys.executable, "-c", IAUV, "run", str(DOCK), "--vehicle", "ros", "--ros-mode",
                            mode, "--quiet", "--json", str(out)], env=env, cwd=ROOT, timeout=600,
                           check=False)
            if not out.is_file():
                return 0.0
            summary = json.loads(out.read_text())
        finally:
            if stub is not None:
                _stop(stub)
            _stop(core)
    if summary["status"] != "SUCCESS":
        return 0.0
    return float(summary["sim_time_s"]) / float(summary["wall_time_s"])


METRICS = {"ros_mission_rtf": lambda: mission_rtf("cola2"),
           "ros_mission_rtf_devices": lambda: mission_rtf("devices")}
