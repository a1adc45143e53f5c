"""Failure branches reached as a user reaches them: a mission file and a scenario file whose fault strikes
during the run (``docs/scenarios.md``, faults fired by the world or by ``iauv.tools.faults``), on the stub
vehicle with modelled perception. Each test asserts the reason the branch reports, which nodes ran to
which outcome, and the true world state at the end.

``RETREAT_SKIPPED`` (``stow_arm``'s retreat that times out and is skipped) is not reached here: no fault
kind of the stub acts on the arm, and every arm pose the missions leave it in can retreat.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np

_ENTRY_POINT = any(ep.value == "iauv.tools.pytest_plugin"
                   for ep in importlib.metadata.entry_points(group="pytest11"))
pytest_plugins = [] if _ENTRY_POINT else ["iauv.tools.pytest_plugin"]

DATA = Path(__file__).parent / "data"
DOCK = "missions/dock.yaml"


def assert_left_safe(trial, trace) -> None:
    assert trace.safe_at_end
    assert trial.vehicle.motion.active_requests() == []
    trial.vehicle.advance(1.0)
    assert np.max(np.abs(trial.world["thrust_n"])) < 0.5


def test_a_side_current_during_the_push_leaves_the_probes_unseated(iauv_mission, iauv_trial):
    trial = iauv_trial(iauv_mission(DOCK, attempts=1),
                       scenario=DATA / "scenarios/side_current_during_push.yaml", seed=1)
    trace = trial.run()
    assert trace.status == "FAILURE"
    assert trace.failure_reasons == ["NOT_SEATED"]
    assert trace.last_failure["node"] == "push"
    assert trace.statuses("Homing") == ["RUNNING", "SUCCESS"]      # homed, then pushed off the funnels
    assert trace.statuses("Push") == ["RUNNING", "FAILURE"]
    (t_fired, fault), = trial.fired
    assert fault.kind == "current_gust" and abs(t_fired - trace.first_time_s("Push")) < 0.11
    assert not trial.world["docked"]
    assert_left_safe(trial, trace)


def test_a_current_into_the_panel_keeps_the_vehicle_from_undocking(iauv_trial):
    trial = iauv_trial(str(DATA / "missions/branches/undock.yaml"),
                       scenario=DATA / "scenarios/current_against_undocking.yaml", seed=1)
    trace = trial.run()
    assert trace.status == "FAILURE"
    assert trace.failure_reasons == ["UNDOCK_TIMEOUT"]
    assert trace.statuses("undock") == ["RUNNING", "FAILURE"]
    assert trial.summary["sim_time_s"] > 10.0                        # the undock's timeout_s ran out
    start_x = -0.70                                                  # the docked start, in the panel frame
    assert trial.world["vehicle"]["in_panel"]["position_m"][0] > start_x - 0.2   # still at the panel
    assert_left_safe(trial, trace)


def test_an_approach_to_a_panel_never_seen_fails_not_mapped(iauv_trial):
    trial = iauv_trial(str(DATA / "missions/branches/approach_even_unmapped.yaml"),
                       scenario=DATA / "scenarios/panel_never_seen.yaml", seed=2)
    trace = trial.run()
    assert trace.status == "FAILURE"
    # map_panel's failure was swallowed by the force_success; the approach's is the final one.
    assert trace.failure_reasons == ["PANEL_NOT_FOUND", "NOT_MAPPED"]
    assert [f["node"] for f in trace.failures] == ["map_panel", "go_to_approach_waypoint"]
    assert trace.outcomes("map_panel") == ["FAILURE"]
    assert trace.outcomes("go_to_approach_waypoint") == ["FAILURE"]   # at its first tick: nothing to approach
    assert not trial.world["navigation"]["mapped"]
    assert_left_safe(trial, trace)
