"""The pytest plugin: its fixtures inside a pytest session of their own, the ``--iauv-coverage`` report,
and the trace assertions' messages."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import pytest

_ENTRY_POINT = any(ep.value == "executive.pytest_plugin"
                   for ep in importlib.metadata.entry_points(group="pytest11"))
pytest_plugins = ["pytester"] + ([] if _ENTRY_POINT else ["executive.pytest_plugin"])
PLUGIN_ARGS = [] if _ENTRY_POINT else ["-p", "executive.pytest_plugin"]

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"
CHECKED_IN = ROOT / "tests" / "data" / "logs" / "dock_homing_blackout.mcap"

SESSION = f"""
DOCK = {str(DOCK)!r}
LOG = {str(CHECKED_IN)!r}


def test_a_blind_camera_fails_the_mapping(iauv_trial):
    trial = iauv_trial(DOCK, seed=2)
    trial.inject("camera_blackout", {{"camera": "front"}}, at_s=0.0)
    trace = trial.run()
    assert trace.status == "FAILURE"
    trace.assert_failure("PANEL_NOT_FOUND", last=True)
    trace.assert_not_reached("Approach")


def test_the_recorded_log_replays(iauv_replay):
    result = iauv_replay(LOG)
    assert result.identical
    assert result.trace.statuses("home") == ["RUNNING", "HALTED"]


def test_a_mission_loads_with_overrides(iauv_mission):
    assert iauv_mission(DOCK, attempts=2).parameters["attempts"] == 2
"""


def test_the_fixtures_run_missions_and_replays_in_a_session_and_coverage_is_reported(pytester):
    pytester.makepyfile(test_session=SESSION)
    result = pytester.runpytest_subprocess(*PLUGIN_ARGS, "--iauv-coverage", "-q")
    result.assert_outcomes(passed=3)
    result.stdout.fnmatch_lines([
        "*iauv mission coverage*",
        "mission dock: 10/11 nodes ran",
        "  Docking mission: failure",
        "  Docking mission/map_panel: success, failure",
        "  Docking mission/Docking attempts/sequence/guard: failure",
        "  Docking mission/Docking attempts/sequence/guard/timeout/home: halted",
        "  Docking mission/Docking attempts/sequence/push: never ran",
    ])


def test_without_the_option_there_is_no_coverage_report(pytester):
    pytester.makepyfile(test_session=SESSION)
    result = pytester.runpytest_subprocess(*PLUGIN_ARGS, "-q", "-k", "overrides")
    result.assert_outcomes(passed=1, deselected=2)
    assert "iauv mission coverage" not in result.stdout.str()


@pytest.fixture(scope="module")
def short_trace():
    from executive.loader import load_mission
    from executive.pytest_plugin import MissionTrial

    trial = MissionTrial(load_mission(DOCK), seed=1, timeout_s=3.0)
    return trial.run()


def test_trace_assertions_fail_with_what_happened(short_trace):
    with pytest.raises(AssertionError, match=r"node 'push' never ran; nodes that ran: Docking mission, "):
        short_trace.assert_reached("push")
    with pytest.raises(AssertionError, match=r"statuses \['RUNNING', 'HALTED'\], expected \['RUNNING'\]"):
        short_trace.assert_statuses("Approach", ["RUNNING"])
    with pytest.raises(AssertionError, match="expected last failure reason PANEL_LOST; failures: "
                                             r"\['MISSION_TIMEOUT'\]"):
        short_trace.assert_failure("PANEL_LOST", last=True)
    with pytest.raises(AssertionError, match="started 1 times, expected 2"):
        short_trace.assert_attempts("Approach", 2)
    with pytest.raises(KeyError, match="'timeout' names 2 nodes; use a path"):
        short_trace.statuses("timeout")
    # And they pass on what did happen.
    short_trace.assert_reached("map_panel")
    short_trace.assert_statuses("Approach", ["RUNNING", "HALTED"])
    short_trace.assert_failure("MISSION_TIMEOUT", last=True)
    short_trace.assert_attempts("Approach", 1)


def test_coverage_merges_outcomes_over_runs_of_a_mission(short_trace):
    from executive.pytest_plugin import Coverage

    coverage = Coverage()
    coverage.add("dock", short_trace)
    first = coverage.as_dict()["dock"]
    assert first["Docking mission/map_panel"] == ["SUCCESS"]
    assert first["Docking mission/Docking attempts/sequence/timeout/go_to_approach_waypoint"] == ["HALTED"]
    assert first["Docking mission/Docking attempts/sequence/push"] is None
    coverage.add("dock", short_trace)
    assert coverage.as_dict()["dock"] == first
    assert coverage.lines()[0] == "mission dock: 6/11 nodes ran"
