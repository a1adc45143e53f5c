"""The pytest plugin: its fixtures inside a pytest session of their own, the ``--iauv-coverage`` report,
and the trace assertions' messages."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import pytest

_ENTRY_POINT = any(ep.value == "iauv.tools.pytest_plugin"
                   for ep in importlib.metadata.entry_points(group="pytest11"))
pytest_plugins = ["pytester"] + ([] if _ENTRY_POINT else ["iauv.tools.pytest_plugin"])
PLUGIN_ARGS = [] if _ENTRY_POINT else ["-p", "iauv.tools.pytest_plugin"]

ROOT = Path(__file__).resolve().parents[1]
CHECKED_IN = ROOT / "tests" / "data" / "logs" / "dock_homing_blackout.mcap"

# A small mission of the tests' own, so that what they expect does not follow missions/dock.yaml's edits.
DEMO = """\
mission: demo
description: A mission for the plugin's tests; it fails on purpose.
parameters:
  pause_s: {type: float, default: 0.5, description: how long the first wait lasts}
tree:
  name: root
  sequence:
    - phase: Prepare
      wait: {duration_s: $pause_s}
    - name: attempts
      retry:
        attempts: 2
        child:
          sequence:
            - name: try
              wait: {duration_s: 0.3}
            - fail: {reason: PLANNED, message: fails on purpose}
    - name: never
      succeed: {}
"""

SESSION = f"""
from pathlib import Path

DEMO = str(Path(__file__).parent / "demo.yaml")
LOG = {str(CHECKED_IN)!r}


def test_the_demo_mission_fails_after_two_attempts(iauv_trial):
    trace = iauv_trial(DEMO, seed=2).run()
    assert trace.status == "FAILURE"
    trace.assert_failure("PLANNED", last=True)
    trace.assert_attempts("try", 2)
    trace.assert_not_reached("never")


def test_a_timed_fault_fires_in_a_trial(iauv_trial):
    trial = iauv_trial(DEMO, seed=2)
    trial.inject("dvl_dropout", at_s=0.2, duration_s=0.2)
    trial.run()
    assert [f.kind for _, f in trial.fired] == ["sensor_dropout"]


def test_the_recorded_log_replays(iauv_replay):
    result = iauv_replay(LOG)
    assert result.identical
    assert result.trace.statuses("home") == ["RUNNING", "HALTED"]


def test_a_mission_loads_with_overrides(iauv_mission):
    assert iauv_mission(DEMO, pause_s=0.1).parameters["pause_s"] == 0.1
"""


def test_the_fixtures_run_missions_and_replays_in_a_session_and_coverage_is_reported(pytester):
    pytester.makefile(".yaml", demo=DEMO)
    pytester.makepyfile(test_session=SESSION)
    result = pytester.runpytest_subprocess(*PLUGIN_ARGS, "--iauv-coverage", "-q")
    result.assert_outcomes(passed=4)
    result.stdout.fnmatch_lines([
        "*iauv mission coverage*",
        "mission demo: 6/7 nodes ran",
        "  root: failure",
        "  root/wait: success",
        "  root/attempts/sequence: failure",
        "  root/attempts/sequence/try: success",
        "  root/never: never ran",
        "mission dock: 12/47 nodes ran",   # the checked-in log: the panel is found at the first look
        "  Docking mission/Docking attempts/sequence/guard: failure",
        "  Docking mission/Docking attempts/sequence/guard/timeout/home: halted",
        "  Docking mission/Docking attempts/sequence/push: never ran",
    ])


def test_without_the_option_there_is_no_coverage_report(pytester):
    pytester.makefile(".yaml", demo=DEMO)
    pytester.makepyfile(test_session=SESSION)
    result = pytester.runpytest_subprocess(*PLUGIN_ARGS, "-q", "-k", "overrides")
    result.assert_outcomes(passed=1, deselected=3)
    assert "iauv mission coverage" not in result.stdout.str()


@pytest.fixture(scope="module")
def short_trace(tmp_path_factory):
    from iauv.executive.loader import load_mission
    from iauv.tools.pytest_plugin import MissionTrial

    path = tmp_path_factory.mktemp("demo") / "demo.yaml"
    path.write_text(DEMO, encoding="utf-8")
    return MissionTrial(load_mission(path), seed=1, timeout_s=0.65).run()


def test_trace_assertions_fail_with_what_happened(short_trace):
    with pytest.raises(AssertionError, match=r"node 'never' never ran; nodes that ran: root, root/wait, "):
        short_trace.assert_reached("never")
    with pytest.raises(AssertionError, match=r"statuses \['RUNNING', 'HALTED'\], expected \['RUNNING'\]"):
        short_trace.assert_statuses("try", ["RUNNING"])
    with pytest.raises(AssertionError, match="expected last failure reason PLANNED; failures: "
                                             r"\['MISSION_TIMEOUT'\]"):
        short_trace.assert_failure("PLANNED", last=True)
    with pytest.raises(AssertionError, match="started 1 times, expected 2"):
        short_trace.assert_attempts("try", 2)
    with pytest.raises(KeyError, match="no node 'nowhere' in the tree"):
        short_trace.statuses("nowhere")
    # And they pass on what did happen.
    short_trace.assert_reached("Prepare")
    short_trace.assert_statuses("try", ["RUNNING", "HALTED"])
    short_trace.assert_failure("MISSION_TIMEOUT", last=True)
    short_trace.assert_attempts("try", 1)


def test_a_name_shared_by_several_nodes_must_be_given_as_a_path(short_trace):
    from iauv.tools.recorder import Trace

    tree = [dict(n) for n in short_trace.tree]
    tree[-1]["name"] = "try"                  # a second node called 'try'
    trace = Trace(tree, short_trace.ticks)
    with pytest.raises(KeyError, match="'try' names 2 nodes; use a path: root/attempts/sequence/try, "):
        trace.statuses("try")
    assert trace.statuses("root/attempts/sequence/try") == ["RUNNING", "HALTED"]


def test_coverage_merges_outcomes_over_runs_of_a_mission(short_trace):
    from iauv.tools.pytest_plugin import Coverage

    coverage = Coverage()
    coverage.add("demo", short_trace)
    first = coverage.as_dict()["demo"]
    assert first["root/wait"] == ["SUCCESS"]
    assert first["root/attempts/sequence/try"] == ["HALTED"]
    assert first["root/never"] is None
    coverage.add("demo", short_trace)
    assert coverage.as_dict()["demo"] == first
    assert coverage.lines()[0] == "mission demo: 5/7 nodes ran"
