"""``iauv run`` stops cleanly on SIGTERM and SIGINT, with or without ``--log``: exit 130, a JSON summary
with status INTERRUPTED, the vehicle stopped; a second signal during the clean stop shortens it but the
summary is still written and the log still verifies (tools/stopping.py)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

from iauv.tools.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"


def start_run(tmp_path: Path, log: bool) -> subprocess.Popen:
    code = "import sys; from iauv.tools.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["run", str(DOCK), "--perception", "images", "--json", str(tmp_path / "summary.json")]
    if log:
        args += ["--log", str(tmp_path / "run.mcap")]
    return subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)


def wait_until_running(proc: subprocess.Popen) -> None:
    """Until the run has printed its first progress line (the tree is ticking)."""
    for line in proc.stderr:
        if line.startswith("["):
            return
    raise AssertionError("the run ended before it started ticking")


@pytest.mark.parametrize("log", [False, True], ids=["unrecorded", "recorded"])
@pytest.mark.parametrize("signals", [[signal.SIGTERM], [signal.SIGINT], [signal.SIGINT, signal.SIGINT],
                                     [signal.SIGTERM, signal.SIGTERM, signal.SIGINT]],
                         ids=["term", "int", "int-twice", "three"])
def test_a_signal_stops_the_run_cleanly_with_a_summary_and_a_log_that_verifies(signals, log, tmp_path,
                                                                                capsys):
    proc = start_run(tmp_path, log)
    try:
        wait_until_running(proc)
        for signum in signals:
            proc.send_signal(signum)
        proc.stderr.read()
        assert proc.wait(timeout=300) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert summary["status"] == "INTERRUPTED"
    assert summary["failures"][-1]["reason"] == "INTERRUPTED"
    if log:
        assert main(["replay", "--verify", str(tmp_path / "run.mcap")]) == 0
        assert "verify: identical" in capsys.readouterr().out


@pytest.mark.parametrize("log", [False, True], ids=["unrecorded", "recorded"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["int", "term"])
def test_a_signal_stops_a_run_the_monitor_holds_paused(signum, log, tmp_path, capsys):
    """``--monitor --paused`` holds the run at the gate until the page resumes it; a signal lets it go on to
    its next tick and stop there, as an unpaused run does (nobody opens the page here)."""
    code = "import sys; from iauv.tools.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["run", str(DOCK), "--perception", "model", "--monitor", "0", "--paused", "--quiet",
            "--json", str(tmp_path / "summary.json")]
    if log:
        args += ["--log", str(tmp_path / "run.mcap")]
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        line = proc.stderr.readline()
        assert line.startswith("iauv monitor: http://127.0.0.1:") and "paused" in line, line
        url = line.split()[2]
        # As the page asks: "pause" answers once the run is held at the gate (inside the run, with the
        # signal handlers in place), with the mission time it is held at.
        request = urllib.request.Request(url + "api/control", data=b'{"action": "pause"}', method="POST",
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=60) as answer:
            assert json.loads(answer.read())["t_s"] == 0.0
        proc.send_signal(signum)
        proc.communicate(timeout=60)        # (a run still held would time out here)
        assert proc.returncode == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert summary["status"] == "INTERRUPTED" and summary["ticks"] <= 1
    if log:
        assert main(["replay", "--verify", str(tmp_path / "run.mcap")]) == 0
        assert "verify: identical" in capsys.readouterr().out
