"""Failure branches reached as a user reaches them: a mission file and a scenario file whose fault strikes
during the run (``docs/scenarios.md``, faults fired by the world or by ``iauv.tools.faults``), on the stub
vehicle with modelled perception. Each test asserts the reason the branch reports, which nodes ran to
which outcome, and the true world state at the end.

``RETREAT_SKIPPED`` is a failure ``stow_arm`` recovers from itself (the retreat is skipped and the arm folds),
so it is not in the run's failures; it is reported as an INFO record of the ``iauv.mission`` logger
(printed among the progress lines by ``iauv run``), which the test reads.
"""

from __future__ import annotations

import importlib.metadata
import logging
from pathlib import Path

import numpy as np

from iauv.vehicles.arm_kinematics import load_arm_config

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


def test_a_wall_behind_the_vehicle_stops_a_back_away_with_its_own_reason(iauv_trial):
    # The dock mission's search backs away to widen the view; from a start against the tank's end wall
    # it cannot, and says so as BACK_AWAY_TIMEOUT (not the undock's reason: the vehicle was not docked).
    trial = iauv_trial(str(DATA / "missions/branches/back_away.yaml"),
                       scenario=DATA / "scenarios/against_the_south_wall.yaml", seed=1)
    trace = trial.run()
    assert trace.status == "FAILURE"
    assert trace.failure_reasons == ["BACK_AWAY_TIMEOUT"]
    assert trace.statuses("back_away") == ["RUNNING", "FAILURE"]
    assert trial.summary["sim_time_s"] > 15.0                        # the timeout_s ran out
    wall_x_m, hull_radius_m = -8.0, 0.75                             # vehicles/config/tank.yaml
    x_m = trial.world["vehicle"]["position_m"][0]
    assert -6.95 - x_m < 1.0 and x_m > wall_x_m + hull_radius_m - 0.2   # held at the wall, short of 1.5 m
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


def _retreat_records(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if "RETREAT_SKIPPED" in r.getMessage()]


def test_an_arm_joint_stuck_while_stowing_skips_the_retreat_and_the_arm_still_folds(iauv_trial, caplog):
    stowed = np.array(load_arm_config().stowed_q_rad)
    mission = str(DATA / "missions/branches/stow.yaml")
    with caplog.at_level(logging.INFO, logger="iauv.mission"):
        trial = iauv_trial(mission, scenario=DATA / "scenarios/arm_joint_stuck_while_stowing.yaml", seed=1)
        trace = trial.run()
    assert trace.status == "SUCCESS" and trace.failures == []     # recovered inside stow_arm
    assert _retreat_records(caplog) == ["stow_arm: RETREAT_SKIPPED: the retreat was not done in time; "
                                         "folding the arm"]
    assert trace.outcomes("stow_arm") == ["SUCCESS"]
    (_, fault), = trial.fired
    assert fault.kind == "arm_joint_stuck" and fault.params["joint"] == 1
    # The retreat waited out its 10 s, then the fold waited for the joint to move again (12 s).
    assert trial.summary["sim_time_s"] - trace.first_time_s("stow_arm") > 12.0
    arm = trial.world["arm"]
    assert np.max(np.abs(np.array(arm["q_true_rad"][:3]) - stowed[:3])) < 0.05   # folded
    assert trial.world["docked"]


def test_without_the_stuck_joint_the_arm_retreats_before_folding(iauv_trial, caplog):
    with caplog.at_level(logging.INFO, logger="iauv.mission"):
        trial = iauv_trial(str(DATA / "missions/branches/stow.yaml"), scenario=DATA / "scenarios/docked.yaml",
                           seed=1)
        trace = trial.run()
    assert trace.status == "SUCCESS" and _retreat_records(caplog) == []
