"""The monitor without a browser: its run gate, its observer, its server, the replay frames and
``iauv show --log LOG --at T`` against ``iauv replay --timeline``."""

from __future__ import annotations

import io
import json
import re
import threading
import urllib.request

import pytest
from monitor_support import DOCK, LOG, timeline_statuses

from iauv.executive.runner import MissionRunner
from iauv.tools import cli
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.monitor.live import LiveMonitor, RunControl
from iauv.tools.monitor.playback import Playback
from iauv.tools.monitor.server import MonitorServer
from iauv.tools.monitor.terminal import LiveTree
from iauv.tools.recorder import read_log

SEED = 1


def _runner(seed: int = SEED) -> tuple[MissionRunner, object]:
    run = assemble(RunSpec(DOCK, seed=seed, perception="model"))
    return run.runner, run.vehicle


def _without_wall_time(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "wall_time_s"}


@pytest.mark.parametrize("at_s", [0.05, 9.0, 11.65, 12.7, 14.6, 20.0])
def test_show_at_a_time_of_a_log_prints_the_statuses_of_the_timeline(capsys, at_s):
    paths = [n["path"] for n in read_log(LOG).tree]
    expected = timeline_statuses(LOG, capsys, at_s)
    assert cli.main(["show", str(DOCK), "--log", str(LOG), "--at", str(at_s), "--format", "ascii"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"t = {at_s:g} s")
    shown = [re.search(r"\[(\w+)\]$", line).group(1) for line in lines[1:]]
    assert shown == [expected.get(path, "INVALID") for path in paths]


def test_show_at_needs_a_log_of_the_same_mission(capsys, tmp_path):
    other = tmp_path / "other.yaml"
    other.write_text("mission: other\ntree:\n  wait: {duration_s: 1}\n", encoding="utf-8")
    assert cli.main(["show", str(other), "--log", str(LOG), "--at", "3"]) == 2
    assert "the log's tree is not the tree of" in capsys.readouterr().err
    assert cli.main(["show", str(DOCK), "--at", "3"]) == 2
    assert "--log and --at go together" in capsys.readouterr().err


def test_the_replay_frames_follow_the_log(capsys):
    playback = Playback(read_log(LOG))
    end = playback.at(playback.times[-1])
    guard = [n["index"] for n in playback.entries if n["path"].endswith("/guard")][0]
    assert end["ended"] == "FAILURE" and end["status"][guard] == "FAILURE"
    assert [f["reason"] for f in end["failures"]] == ["PANEL_LOST"] and end["failures"][0]["index"] == guard
    assert end["blackboard"] == {"dock/attempt": 1}
    assert set(end["view"]) == {"estimate", "panel", "truth"}
    homing = playback.at(12.7)
    assert homing["phase"] == "Homing" and guard in homing["active"]
    assert playback.at(-1.0)["status"] == ["INVALID"] * len(playback.entries)


def test_a_paused_run_keeps_its_mission_time_and_a_step_is_one_tick():
    runner, vehicle = _runner()
    control = RunControl(paused=True)
    runner.set_gate(control)
    results = []
    thread = threading.Thread(target=lambda: results.append(runner.run()))
    thread.start()
    try:
        held_s = control.pause()
        assert held_s == pytest.approx(0.0) and runner.ticks == 0
        after = control.step()
        assert runner.ticks == 1 and after == pytest.approx(1.0 / runner.tick_rate_hz)
        assert control.pause() == after            # still held, at the same mission time
        assert vehicle.clock.now_s() == pytest.approx(after)
        control.resume()
        thread.join(timeout=300)
    finally:
        control.close()
        thread.join(timeout=300)
    plain, _ = _runner()
    assert _without_wall_time(results[0].summary) == _without_wall_time(plain.run().summary)


def test_the_live_observer_builds_nothing_without_a_page_and_the_run_is_unchanged():
    runner, vehicle = _runner()
    live = LiveMonitor(runner, vehicle, RunControl())
    runner.add_observer(live)
    result = runner.run()
    assert live.hub.latest is None
    plain, _ = _runner()
    assert _without_wall_time(result.summary) == _without_wall_time(plain.run().summary)


def test_the_server_streams_frames_to_the_end_and_stops_its_threads():
    runner, vehicle = _runner()
    # Paced at 10x real time: the page gets several frames of the ~30 s mission however fast the machine.
    control = RunControl(paused=True, speed=10.0)
    live = LiveMonitor(runner, vehicle, control)
    runner.add_observer(live)
    runner.set_gate(control)
    before = set(threading.enumerate())
    server = MonitorServer(live, port=0)
    assert server.host == "127.0.0.1"
    frames: list[dict] = []
    ended = threading.Event()

    def read_stream() -> None:
        with urllib.request.urlopen(server.url + "events", timeout=60) as stream:
            event = None
            for raw in stream:
                line = raw.decode().rstrip("\n")
                if line.startswith("event: "):
                    event = line[7:]
                elif line.startswith("data: ") and event != "end":
                    frames.append(json.loads(line[6:]))
                elif line.startswith("data: "):
                    ended.set()
                    return

    reader = threading.Thread(target=read_stream)
    reader.start()
    try:
        with urllib.request.urlopen(server.url + "api/tree", timeout=10) as answer:
            tree = json.loads(answer.read())
        assert tree["mode"] == "live" and len(tree["nodes"]) == len(live.nodes)
        run = threading.Thread(target=lambda: live.finish(runner.run()))
        run.start()
        while not live.hub.clients:          # the page is connected before the run goes on
            threading.Event().wait(0.01)
        request = urllib.request.Request(server.url + "api/control", data=b'{"action": "resume"}',
                                         method="POST")
        with urllib.request.urlopen(request, timeout=10) as answer:
            assert json.loads(answer.read())["paused"] is False
        run.join(timeout=300)
        reader.join(timeout=60)
    finally:
        control.close()
        server.close()
    assert ended.is_set() and frames[-1]["ended"] == "SUCCESS" and frames[-1]["status"][0] == "SUCCESS"
    assert len({frame["t_s"] for frame in frames}) > 2
    assert not [t for t in set(threading.enumerate()) - before if t.is_alive() and t.name == "iauv-monitor"]


def test_the_terminal_tree_shows_the_run_and_its_result():
    runner, _ = _runner()
    out = io.StringIO()
    tree = LiveTree(runner, out)
    runner.add_observer(tree)
    result = runner.run()
    tree.finish(result)
    text = out.getvalue()
    assert "mission dock" in text and "SUCCESS" in text and "Docking mission" in text


@pytest.mark.parametrize("argv, message", [
    (["monitor", "missing.mcap"], "monitor: no such log 'missing.mcap'"),
    (["monitor", str(LOG), "--port", "70000"], "invalid port '70000'"),
    (["run", str(DOCK), "--paused"], "--paused: only with --monitor"),
])
def test_bad_monitor_options_exit_2_with_one_line(capsys, argv, message):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def _read_stream(url: str, frames: list) -> None:
    with urllib.request.urlopen(url + "events", timeout=120) as stream:
        for raw in stream:
            line = raw.decode()
            if line.startswith("event: end"):
                return
            if line.startswith("data: "):
                frames.append(json.loads(line[6:]))


def test_a_recorded_run_watched_by_a_page_replays_identically(tmp_path):
    from iauv.tools.replay import replay

    run = assemble(RunSpec(DOCK, seed=SEED, perception="model", log_path=tmp_path / "watched.mcap"))
    vehicle = run.vehicle
    control = RunControl(paused=True)
    live = LiveMonitor(run.runner, vehicle, control)
    run.runner.add_observer(live)
    run.runner.set_gate(control)
    frames: list = []
    with MonitorServer(live, port=0) as server:
        reader = threading.Thread(target=_read_stream, args=(server.url, frames))
        reader.start()
        while not live.hub.clients:
            threading.Event().wait(0.01)
        control.resume()
        result = run.run()
        live.finish(result)
        reader.join(timeout=60)
    assert result.status == "SUCCESS" and frames[-1]["ended"] == "SUCCESS"
    assert replay(tmp_path / "watched.mcap").identical
    plain, _ = _runner()
    assert _without_wall_time(result.summary) == _without_wall_time(plain.run().summary)
