"""Deterministic replay: a checked-in failing log verifies, record-then-replay is identical, an edited
mission shows where it diverges, a log cut short by SIGKILL still reads and replays, and the replay
vehicle serves what was read when it was read."""

from __future__ import annotations

import shutil
import signal
from pathlib import Path

import numpy as np
import pytest
from slow_run import kill_after_tick

from iauv.executive.loader import load_mission
from iauv.tools import replay as replay_module
from iauv.tools.recorder import RecordedRun, RecordingVehicle, read_log
from iauv.tools.replay import ReplayVehicle, replay, timeline
from iauv.tools.simulated import make_stub_vehicle
from iauv.vehicles.hal import ArmState, DetectionKind

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"
CHECKED_IN = ROOT / "tests" / "data" / "logs" / "dock_homing_blackout.mcap"


def record(tmp_path, seed, *, name="run.mcap", faults=(), **overrides):
    path = tmp_path / name
    mission = load_mission(DOCK, overrides or None)
    run = RecordedRun(mission, make_stub_vehicle(seed), np.random.default_rng([seed, 1]), seed=seed,
                      log_path=path)
    for kind, params, when in faults:
        run.inject(kind, params, **when)
    run.run()
    return path


def edited_dock(tmp_path, old, new):
    """A copy of missions/dock.yaml and its library with one text replacement in each file that has it."""
    folder = tmp_path / "edited"
    shutil.copytree(DOCK.parent, folder, ignore=shutil.ignore_patterns("__pycache__", "*.py"))
    changed = 0
    for target in (folder / "dock.yaml", folder / "lib" / "docking.yaml"):
        text = target.read_text(encoding="utf-8")
        changed += old in text
        target.write_text(text.replace(old, new), encoding="utf-8")
    assert changed
    return folder / "dock.yaml"


def edited_recorded_mission(tmp_path, log_path, old, new):
    """The mission stored in a log, written out with one text replacement in each file that has it."""
    log = read_log(log_path)
    folder = tmp_path / "edited-recorded"
    changed = 0
    for rel, text in log.metadata["mission_texts"].items():
        target = folder / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        changed += old in text
        target.write_text(text.replace(old, new), encoding="utf-8")
    assert changed
    return folder / log.metadata["mission_file"]


def test_the_checked_in_failing_log_replays_identically(capsys):
    log = read_log(CHECKED_IN)
    assert log.complete and log.trace.status == "FAILURE"
    assert log.trace.last_failure["reason"] == "PANEL_LOST"
    result = replay(log)
    assert result.identical, str(result.divergence)
    assert result.status == "FAILURE"
    assert result.compared_segments == len(log.ticks)
    assert replay_module.main([str(CHECKED_IN), "--verify"]) == 0
    assert "verify: identical" in capsys.readouterr().out


@pytest.mark.parametrize("seed, faults", [
    (3, ()),
    (1, (("camera_blackout", {"camera": "front"},
          {"when_node_started": "Homing", "after_s": 1.0, "duration_s": 4.0}),)),
])
def test_a_recorded_seeded_run_replays_identically(tmp_path, seed, faults):
    path = record(tmp_path, seed, faults=faults)
    log = read_log(path)
    result = replay(path)
    assert result.identical, str(result.divergence)
    assert result.status == log.trace.status
    assert len(result.trace.ticks) == len(log.ticks)
    # Identical down to every request's values.
    assert result.trace.outputs() == log.trace.outputs()


def test_an_edited_mission_reports_the_first_divergence_and_the_nodes_that_differ(tmp_path, capsys):
    # Panel lost for 1 s instead of 2 s aborts homing earlier on the same inputs.
    edited = edited_recorded_mission(tmp_path, CHECKED_IN, "panel_lost_s: {type: float, default: 2.0",
                                     "panel_lost_s: {type: float, default: 1.0")
    # (The log was recorded with attempts: 1; the edited mission replays with the same override.)
    result = replay(CHECKED_IN, edited)
    div = result.divergence
    assert div is not None
    assert div.what == "status" and div.node.endswith("/guard")
    assert (div.expected, div.got) == ("no change", "FAILURE")
    recorded_fail = read_log(CHECKED_IN).trace.first_time_s("Homing", "FAILURE")
    assert div.t_s < recorded_fail
    differing = {d.node for d in result.differences}
    assert "Docking mission/Docking attempts/sequence/guard" in differing
    assert replay_module.main([str(CHECKED_IN), "--verify", "--mission", str(edited)]) == 1
    out = capsys.readouterr().out
    assert f"first divergence at tick {div.tick}" in out and "differs: Docking mission" in out


def test_an_edited_request_shows_as_an_output_divergence_of_its_node(tmp_path):
    path = record(tmp_path, 2)
    edited = edited_dock(tmp_path, "push_force_n: {type: float, default: 35.0",
                         "push_force_n: {type: float, default: 30.0")
    div = replay(path, edited).divergence
    assert div is not None and div.what == "output" and div.node == "push"
    assert div.expected[1]["values"][0] == 35.0 and div.got[1]["values"][0] == 30.0


def test_a_run_killed_with_sigkill_leaves_a_log_that_reads_and_replays_up_to_the_kill(tmp_path, capsys):
    path = tmp_path / "killed.mcap"
    assert kill_after_tick(path, 40) == -signal.SIGKILL
    log = read_log(path)
    assert not log.complete and log.trace.status is None
    last_tick = log.ticks[-1]["tick"]
    assert last_tick >= 40
    lines = timeline(log)
    assert lines[-1].startswith(f"log ends at tick {last_tick} ")
    assert any("phase Mapping SUCCESS" in line for line in lines)
    assert replay_module.main([str(path), "--timeline"]) == 0
    assert f"log ends at tick {last_tick}" in capsys.readouterr().out
    result = replay(log)
    assert result.identical, str(result.divergence)
    assert result.status is None                      # the replay too stops at the end of the log
    assert result.compared_segments == len(log.ticks)


def test_the_timeline_shows_phases_faults_failures_and_the_end():
    lines = timeline(read_log(CHECKED_IN))
    text = "\n".join(lines)
    assert lines[0] == "mission dock, seed 1, scenario homing_blackout"
    for expected in ("== phase Homing started", "fault injected: camera_blackout(camera=front)",
                     "!! PANEL_LOST at guard: panel not detected during homing",
                     "run ended: FAILURE (PANEL_LOST: panel not detected during homing)"):
        assert expected in text
    homing = next(i for i, line in enumerate(lines) if "phase Homing started" in line)
    fault = next(i for i, line in enumerate(lines) if "fault injected" in line)
    assert homing < fault


def test_the_replay_command_rejects_missing_files_with_exit_2(tmp_path, capsys):
    assert replay_module.main([str(tmp_path / "none.mcap"), "--verify"]) == 2
    assert "no such log" in capsys.readouterr().err
    assert replay_module.main([str(CHECKED_IN), "--mission", str(tmp_path / "none.yaml")]) == 2


# -- the replay vehicle ---------------------------------------------------------------------------------


class _Arm:
    def __init__(self):
        self.zeroed = False

    def state(self):
        return ArmState(0.0, np.zeros(2) if self.zeroed else np.ones(2), np.zeros(2), self.zeroed, False,
                        (False, False))

    def set_zero(self):
        self.zeroed = True


class _NoArm:
    def state(self):
        raise RuntimeError("this vehicle has no arm")


class _Vehicle:
    def __init__(self, arm):
        self.arm = arm
        self.clock = self.navigation = self.perception = self.motion = None


def test_a_read_that_changes_after_a_request_in_the_same_tick_is_served_in_that_order():
    rec = RecordingVehicle(_Vehicle(_Arm()))
    before = rec.arm.state()
    rec.arm.state()                      # unchanged: recorded once
    rec.arm.set_zero()
    after = rec.arm.state()
    assert [tag for tag, _ in rec.segment.reads["arm"]] == [0, 1]
    served = ReplayVehicle([{"reads": rec.segment.reads}])
    assert np.array_equal(served.arm.state().joint_positions_rad, before.joint_positions_rad)
    served.arm.set_zero()
    got = served.arm.state()
    assert np.array_equal(got.joint_positions_rad, after.joint_positions_rad) and got.initialised


def test_a_read_that_raised_raises_again_in_the_replay():
    rec = RecordingVehicle(_Vehicle(_NoArm()))
    with pytest.raises(RuntimeError):
        rec.arm.state()
    served = ReplayVehicle([{"reads": rec.segment.reads}])
    with pytest.raises(RuntimeError, match="no arm"):
        served.arm.state()


def test_a_key_not_read_in_a_segment_is_served_its_last_recorded_value():
    served = ReplayVehicle([{"reads": {"docked": [[0, True]]}}, {"reads": {}}])
    served.next_segment()
    assert served.docked() is True
    assert served.perception.latest(DetectionKind.VALVE) is None   # never seen: no detection


def test_a_run_with_substituted_behaviours_replays_only_with_the_same_substitutions(tmp_path):
    from iauv.errors import InputError
    from iauv.executive import registry

    text = "mission: subst\ntree:\n  name: root\n  sequence:\n    - wait: {duration_s: 5.0}\n" \
           "    - wait: {duration_s: 0.2}\n"
    path = tmp_path / "subst.yaml"
    path.write_text(text, encoding="utf-8")
    succeed = registry.behaviours()["succeed"]
    substitutions = {"wait": lambda name, params, ctx: succeed(name, params, ctx)}
    log_path = tmp_path / "subst.mcap"
    run = RecordedRun(load_mission(path), make_stub_vehicle(0), np.random.default_rng(0), log_path=log_path,
                      substitutions=substitutions)
    assert run.run().status == "SUCCESS" and run.runner.ticks == 1
    with pytest.raises(InputError, match="substituted behaviours wait"):
        replay(log_path)
    assert replay(log_path, substitutions=substitutions).identical


def test_the_timeline_shows_the_worlds_own_timed_faults_at_the_truths_sampling(tmp_path):
    from iauv.vehicles.stub.scenario import load_scenario

    text = "mission: waits\ntree:\n  name: root\n  sequence:\n    - wait: {duration_s: 3.0}\n"
    mission_path, scenario_path = tmp_path / "waits.yaml", tmp_path / "spike.yaml"
    mission_path.write_text(text, encoding="utf-8")
    scenario_path.write_text("name: spike\nfaults:\n  - kind: depth_spike\n    at_s: 0.5\n"
                             "    duration_s: 1.2\n    params: {offset_m: 0.2}\n", encoding="utf-8")
    log_path = tmp_path / "spike.mcap"
    vehicle = make_stub_vehicle(0, load_scenario(scenario_path))
    RecordedRun(load_mission(mission_path), vehicle, np.random.default_rng(0), log_path=log_path).run()
    lines = timeline(read_log(log_path))
    active = [line for line in lines if "fault active: depth_spike(offset_m=0.2)" in line]
    ended = [line for line in lines if "fault ended: depth_spike(offset_m=0.2)" in line]
    assert len(active) == len(ended) == 1
    assert active[0].split()[0] == "1.0" and ended[0].split()[0] == "2.0"


def test_compare_reports_the_first_changed_segment_whatever_was_changed():
    import copy

    from iauv.tools.replay import compare

    log = read_log(CHECKED_IN)
    assert compare(log.tree, log.ticks, log.tree, log.ticks) is None
    changed = copy.deepcopy(log.ticks)
    seg = next(i for i, m in enumerate(changed) if m["outputs"] and i > 20)
    changed[seg]["outputs"][0][1]["values"][0] += 1e-12           # the smallest change counts
    div = compare(log.tree, log.ticks, log.tree, changed)
    assert (div.segment, div.what) == (seg, "output")
    changed = copy.deepcopy(log.ticks)
    seg = next(i for i, m in enumerate(changed) if m["failures"])
    changed[seg]["failures"][0]["reason"] = "SOMETHING_ELSE"
    div = compare(log.tree, log.ticks, log.tree, changed)
    assert (div.segment, div.what, div.node) == (seg, "failure", "guard")
    div = compare(log.tree, log.ticks, log.tree, log.ticks[:-1])
    assert (div.what, div.expected, div.got) == ("segment", "end", "the end of the run")
    # A recording cut short is compared only as far as it goes.
    assert compare(log.tree, log.ticks[:50], log.tree, log.ticks, complete=False) is None


def test_iauv_replay_reads_a_killed_runs_log_and_rejects_a_missing_one(tmp_path, capsys):
    from iauv.tools import cli

    path = tmp_path / "killed.mcap"
    assert kill_after_tick(path, 20) == -signal.SIGKILL
    assert cli.main(["replay", str(path), "--timeline"]) == 0
    assert "the run did not finish" in capsys.readouterr().out
    assert cli.main(["replay", str(path), "--verify", "--json"]) == 0
    assert '"identical": true' in capsys.readouterr().out
    assert cli.main(["replay", str(tmp_path / "none.mcap")]) == 2
