"""A real ROS 1 master for the tests, and the iauv processes that talk through it.

- :func:`roscore` (a session fixture): ``roscore`` on 127.0.0.1 with a free port, ``ROS_MASTER_URI`` set
  for this test process and its children, every process it started stopped at the end (its own process
  group: roslaunch, rosmaster, rosout).
- :func:`require_ros`: skip when ROS is not installed, except in CI (``CI=true``), where that fails.
- :func:`start_iauv`: ``iauv ...`` in a child process (``rospy.init_node`` runs once per process, so the
  served stub and the executive each get their own), in its own process group, stopped by :func:`stop`.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from iauv.ros import messages
from iauv.ros.messages import INSTALL_HINT, ros_available

ROOT = Path(__file__).resolve().parents[1]
IAUV = "import sys; from iauv.tools.cli import main; sys.exit(main())"


def require_ros() -> None:
    if ros_available():
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"ROS 1 is required in CI: {INSTALL_HINT}")
    pytest.skip("ROS 1 is not installed (docs/ros.md: Install)")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout_s: float = 15.0) -> None:
    """Stop a child started in its own process group: ``sig`` to the group, then SIGKILL."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=timeout_s)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


@pytest.fixture(scope="session")
def roscore(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    require_ros()
    rosgraph = messages.require_ros().rosgraph
    home = tmp_path_factory.mktemp("ros_home")
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    saved = {k: os.environ.get(k) for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOSTNAME", "ROS_HOME")}
    os.environ.update(ROS_MASTER_URI=uri, ROS_IP="127.0.0.1", ROS_HOME=str(home))
    os.environ.pop("ROS_HOSTNAME", None)
    log = open(home / "roscore.log", "w")  # noqa: SIM115 (closed below)
    proc = subprocess.Popen(["roscore", "-p", str(port)], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while not rosgraph.is_master_online(uri):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"roscore did not start: {(home / 'roscore.log').read_text()[-2000:]}")
            time.sleep(0.2)
        yield uri
    finally:
        stop(proc)
        log.close()
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def start_iauv(*args: str, log_path: Path | None = None) -> subprocess.Popen:
    """``iauv ARGS`` in a child process of its own group; stderr to ``log_path`` (else a pipe, text)."""
    err = open(log_path, "w") if log_path is not None else subprocess.PIPE  # noqa: SIM115
    proc = subprocess.Popen([sys.executable, "-c", IAUV, *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=err, text=True, start_new_session=True)
    if log_path is not None:
        err.close()
    return proc
