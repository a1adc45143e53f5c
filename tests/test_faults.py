"""Fault injection: building faults, firing them on node starts or at a time, scenario-file triggers."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from py_trees.common import Status

from iauv.errors import ScenarioError
from iauv.executive.loader import parse_mission
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.faults import ALIASES, FaultInjector, make_fault
from iauv.tools.replay import timeline
from iauv.vehicles.stub.scenario import FAULT_KINDS, load_scenario

WAITS = """\
mission: waits
tree:
  name: root
  sequence:
    - phase: First
      wait: {duration_s: 1.0}
    - name: second
      wait: {duration_s: 2.0}
"""


def waits_mission(tmp_path):
    path = tmp_path / "waits.yaml"
    path.write_text(WAITS, encoding="utf-8")
    return parse_mission(WAITS, path)


def recorded(mission, seed=0, scenario=None, **kwargs):
    return assemble(RunSpec(mission, scenario=scenario, seed=seed, perception="model", keep_trace=True,
                            **kwargs))


# -- building faults -----------------------------------------------------------------------------------


def test_make_fault_needs_exactly_one_trigger():
    with pytest.raises(ScenarioError, match="exactly one"):
        make_fault("valve_stuck")
    with pytest.raises(ScenarioError, match="exactly one"):
        make_fault("valve_stuck", at_s=1.0, when_node_started="home")


def test_make_fault_rejects_unknown_kinds_and_bad_params_with_one_line_errors():
    with pytest.raises(ScenarioError, match="unknown fault kind 'laser_blackout'"):
        make_fault("laser_blackout", at_s=0.0)
    with pytest.raises(ScenarioError, match="camera"):
        make_fault("camera_blackout", {"camera": "rear"}, at_s=0.0)
    with pytest.raises(ScenarioError, match="duration_s"):
        make_fault("current_gust", {"force_ned_n": [1.0, 0.0, 0.0]}, at_s=0.0)


def test_aliases_expand_to_a_kind_and_its_params():
    fault = make_fault("dvl_dropout", when_node_started="Approach", after_s=2.0, duration_s=3.0)
    assert (fault.kind, dict(fault.params)) == ("sensor_dropout", {"sensor": "dvl"})
    assert (fault.node_started, fault.after_s, fault.duration_s) == ("Approach", 2.0, 3.0)
    assert all(kind in FAULT_KINDS for kind, _ in ALIASES.values())


def test_every_kind_of_the_task_can_be_built():
    kinds = {
        "camera_blackout": {"camera": "front"}, "detection_dropout": {"detector": "panel"},
        "sensor_dropout": {"sensor": "dvl"}, "depth_spike": {"offset_m": 0.5},
        "thruster_failure": {"thruster": 2}, "current_gust": {"force_ned_n": [0.0, 20.0, 0.0]},
        "valve_stuck": {}, "panel_moved": {"delta_position_m": [0.1, 0.0, 0.0]},
    }
    for kind, params in kinds.items():
        assert make_fault(kind, params, at_s=1.0, duration_s=2.0).kind == kind


# -- firing ---------------------------------------------------------------------------------------------


def test_a_node_triggered_fault_fires_after_s_after_the_node_starts(tmp_path):
    run = recorded(waits_mission(tmp_path))
    run.inject("depth_spike", {"offset_m": 0.7}, when_node_started="second", after_s=0.5, duration_s=1.0)
    run.run()
    (t_s, fault), = run.injector.fired
    started_s = run.trace.first_time_s("second")
    assert started_s == pytest.approx(1.0, abs=0.11)
    assert t_s == pytest.approx(started_s + 0.5, abs=1e-6)
    # The world applied and then cleared it after its duration.
    log = [(action, f.kind) for _, action, f in run.vehicle.world.fault_log]
    assert log == [("injected", "depth_spike"), ("cleared", "depth_spike")]


def test_a_phase_name_triggers_like_a_node_name(tmp_path):
    run = recorded(waits_mission(tmp_path))
    run.inject("valve_stuck", when_node_started="First")
    run.run()
    (t_s, _), = run.injector.fired
    assert t_s == pytest.approx(0.0, abs=1e-9)


def test_a_fault_at_a_time_fires_after_the_first_tick_at_or_past_it(tmp_path):
    run = recorded(waits_mission(tmp_path))
    run.inject("camera_blackout", {"camera": "front"}, at_s=1.25, duration_s=0.5)
    run.run()
    (t_s, _), = run.injector.fired
    assert 1.25 - 1e-9 <= t_s < 1.25 + 0.1 + 1e-9


def test_a_trigger_on_a_node_that_never_starts_never_fires(tmp_path):
    never = "duration_s: 2.0}\n    - name: never\n      wait: {duration_s: 1.0"
    text = WAITS.replace("duration_s: 2.0", never)
    text = text.replace("  sequence:", "  selector:")
    path = tmp_path / "selector.yaml"
    path.write_text(text, encoding="utf-8")
    run = recorded(parse_mission(text, path))
    run.inject("valve_stuck", when_node_started="never")
    run.run()
    assert run.injector.fired == []
    assert [f.kind for f in run.injector.pending] == ["valve_stuck"]


def test_a_fault_fires_once_even_when_its_node_starts_again():
    @dataclass
    class Info:
        t_s: float
        root: object

    class Node:
        def __init__(self):
            self.name, self.status, self.children = "n", Status.INVALID, []

        def iterate(self):
            yield self

    class Vehicle:
        def __init__(self):
            self.injected = []

        def inject(self, fault):
            self.injected.append(fault)

    node, vehicle = Node(), Vehicle()
    injector = FaultInjector(vehicle, [make_fault("valve_stuck", when_node_started="n")])
    for t_s, status in enumerate([Status.RUNNING, Status.SUCCESS, Status.INVALID, Status.RUNNING]):
        node.status = status
        injector(Info(float(t_s), node))
    assert len(vehicle.injected) == 1


def test_an_unknown_node_name_in_a_scenario_is_reported_at_its_line(tmp_path):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text("name: bad\nfaults:\n  - kind: valve_stuck\n    when: {node_started: Nowhere}\n",
                        encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        recorded(waits_mission(tmp_path), scenario=load_scenario(scenario))
    assert str(info.value).startswith(f"{scenario}:3:5:")
    assert "'Nowhere'" in str(info.value)


def test_a_scenario_files_node_triggered_faults_are_fired_by_the_run(tmp_path):
    scenario = tmp_path / "triggered.yaml"
    scenario.write_text("name: triggered\nfaults:\n"
                        "  - kind: detection_dropout\n    when: {node_started: second, after_s: 0.2}\n"
                        "    params: {detector: panel}\n"
                        "  - kind: depth_spike\n    at_s: 0.5\n    duration_s: 0.3\n"
                        "    params: {offset_m: 0.2}\n", encoding="utf-8")
    run = recorded(waits_mission(tmp_path), scenario=load_scenario(scenario))
    run.run()
    # The triggered one is the executive's; the timed one the world fired by itself.
    assert [f.kind for _, f in run.injector.fired] == ["detection_dropout"]
    world_log = [(action, f.kind) for _, action, f in run.vehicle.world.fault_log]
    assert ("injected", "depth_spike") in world_log and ("injected", "detection_dropout") in world_log
    # The injection is in the trace, at the tick it fired.
    (t_s, fault), = run.trace.faults
    assert fault["kind"] == "detection_dropout"
    assert t_s == pytest.approx(run.trace.first_time_s("second") + 0.2, abs=1e-6)


def test_faults_cannot_be_added_once_the_run_has_started(tmp_path):
    run = recorded(waits_mission(tmp_path))
    run.run()
    with pytest.raises(RuntimeError, match="before the run"):
        run.inject("valve_stuck", at_s=0.0)


def test_iauv_run_fires_the_scenarios_node_triggered_faults_without_a_log(tmp_path):
    import json
    from pathlib import Path

    from iauv.tools import cli

    root = Path(__file__).resolve().parents[1]
    summary = tmp_path / "summary.json"
    code = cli.main(["run", str(root / "missions" / "dock.yaml"), "--seed", "1", "--perception", "model",
                     "--quiet", "--scenario", str(root / "tests" / "data" / "logs" / "homing_blackout.yaml"),
                     "--timeout-s", "40", "--json", str(summary)])
    assert code == 1
    data = json.loads(summary.read_text(encoding="utf-8"))
    # The blackout struck during homing: the guard aborted it.
    assert data["failures"][0]["reason"] == "PANEL_LOST" and data["failures"][0]["node"] == "guard"
    assert {"kind": "camera_blackout", "params": {"camera": "front"},
            "when": {"node_started": "Homing", "after_s": 1.0}} in data["world"]["active_faults"]


def test_the_timeline_ends_a_node_triggered_valve_stuck_after_its_duration(tmp_path):
    """The valve holds a node-triggered valve_stuck itself (not the world): the truth lists it as active
    for its duration all the same, so the timeline ends it when it ends, not at the next truth sample."""
    run = recorded(waits_mission(tmp_path))
    run.inject("valve_stuck", when_node_started="second", duration_s=1.0)
    run.run()
    lines = timeline(run.trace)
    (injected,) = [line for line in lines if "fault injected: valve_stuck" in line]
    (ended,) = [line for line in lines if "fault ended: valve_stuck" in line]
    t_injected, t_ended = (float(line.split(" s ")[0]) for line in (injected, ended))
    assert t_ended - t_injected >= 1.0 - 1e-6
