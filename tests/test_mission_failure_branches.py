"""missions/dock.yaml down its failure branches, on the stub vehicle with modelled perception.

Each test drives the mission with faults fired by the executive (``executive.faults``) and asserts on the
recorded trace: which nodes ran, their status sequences, the failure reasons, the number of docking
attempts, and the final true world state (docked or not, the vehicle left safe).
"""

from __future__ import annotations

import importlib.metadata

import numpy as np

_ENTRY_POINT = any(ep.value == "iauv.tools.pytest_plugin"
                   for ep in importlib.metadata.entry_points(group="pytest11"))
pytest_plugins = [] if _ENTRY_POINT else ["iauv.tools.pytest_plugin"]

DOCK = "missions/dock.yaml"


def assert_vehicle_safe(trial, trace):
    """The runner ended with safe_stop and nothing left active; stepping on, the thrust dies away (the
    thrusters' own lag keeps a fraction of a newton for a moment)."""
    assert trace.safe_at_end
    assert trial.vehicle.motion.active_requests() == []
    trial.vehicle.advance(1.0)
    assert np.max(np.abs(trial.world["thrust_n"])) < 0.5


def test_a_blackout_during_homing_aborts_it_and_the_second_attempt_docks(iauv_trial):
    trial = iauv_trial(DOCK, seed=1)
    trial.inject("camera_blackout", {"camera": "front"}, when_node_started="Homing", after_s=1.0,
                 duration_s=4.0)
    trace = trial.run()
    assert trace.status == "SUCCESS"
    assert trace.statuses("Homing") == ["RUNNING", "FAILURE", "RUNNING", "SUCCESS"]
    assert trace.failure_reasons == ["PANEL_LOST"]
    assert trace.last_failure["node"] == "guard"
    trace.assert_attempts("Approach", 2)
    assert trace.starts("home") == 2
    assert trial.summary["dockings"][-1]["attempts"] == 2
    assert trial.world["docked"]
    # The fault struck one second after homing started.
    (t_fired, fault), = trial.fired
    assert fault.kind == "camera_blackout"
    assert abs(t_fired - (trace.first_time_s("Homing") + 1.0)) < 0.11


def test_when_every_attempt_loses_the_panel_the_mission_fails_with_the_last_reason(iauv_mission, iauv_trial):
    trial = iauv_trial(iauv_mission(DOCK, attempts=2), seed=1)
    trial.inject("front_camera_blackout", when_node_started="Homing", after_s=1.0)   # for good
    trace = trial.run()
    assert trace.status == "FAILURE"
    trace.assert_attempts("Approach", 2)
    assert trace.statuses("Docking attempts") == ["RUNNING", "FAILURE"]
    # Attempt 1 loses the panel while homing; attempt 2 never sees it again to face it, so it forgets the map
    # and looks for the panel again: a look, a wider look, eight turns, none sees anything (the camera is
    # blind for good), and the mission fails with that search's reason.
    assert trace.failure_reasons == ["PANEL_LOST", "PANEL_LOST"] + ["PANEL_NOT_FOUND"] * 10
    assert [f["node"] for f in trace.failures][:2] == ["guard", "face_panel"]
    assert trace.outcomes("face_panel") == ["SUCCESS", "FAILURE"]
    assert trace.outcomes("forget_panel") == ["SUCCESS"]
    assert trace.statuses("Map it again") == ["RUNNING", "FAILURE"]
    assert trace.starts("Face the panel again") == 0
    assert trial.summary["failures"][-1]["reason"] == "PANEL_NOT_FOUND"
    assert not trial.world["docked"]
    assert_vehicle_safe(trial, trace)


def test_a_camera_blind_from_the_start_never_maps_the_panel(iauv_trial):
    trial = iauv_trial(DOCK, seed=2)
    trial.inject("camera_blackout", {"camera": "front"}, at_s=0.0)
    trace = trial.run()
    assert trace.status == "FAILURE"
    # One look, a second look after backing away for a wider view, eight looks turning in place, then the
    # search near the survey position (eight more): none finds anything.
    assert set(trace.failure_reasons) == {"PANEL_NOT_FOUND"} and len(trace.failure_reasons) >= 10
    assert trace.outcomes("back_away") == ["SUCCESS"]
    assert trace.outcomes("go_near")[-1:] == ["SUCCESS"]
    assert trace.statuses("Mapping") == ["RUNNING", "FAILURE"]
    trace.assert_not_reached("Approach")
    assert not trial.world["navigation"]["mapped"]
    assert_vehicle_safe(trial, trace)


def test_a_panel_moved_out_of_view_is_never_found(iauv_trial, tmp_path):
    scenario = tmp_path / "moved.yaml"
    scenario.write_text("name: panel_moved_away\n"
                        "faults:\n"
                        "  - kind: panel_moved\n"
                        "    at_s: 0.0\n"
                        "    params: {delta_position_m: [0.0, 6.0, 0.0]}\n", encoding="utf-8")
    trial = iauv_trial(DOCK, scenario=scenario, seed=3)
    trace = trial.run()
    assert trace.status == "FAILURE"
    trace.assert_failure("PANEL_NOT_FOUND", last=True)
    trace.assert_not_reached("Homing")
    assert not trial.world["docked"]
    assert_vehicle_safe(trial, trace)


def test_a_short_dvl_dropout_during_the_approach_is_ridden_out(iauv_trial):
    trial = iauv_trial(DOCK, seed=1)
    trial.inject("dvl_dropout", when_node_started="Approach", after_s=2.0, duration_s=3.0)
    trace = trial.run()
    assert trace.status == "SUCCESS"
    assert trace.failures == []
    assert trace.statuses("Approach") == ["RUNNING", "SUCCESS"]
    assert trial.world["docked"]
    assert [f.params["sensor"] for _, f in trial.fired] == ["dvl"]


def test_a_lasting_dvl_dropout_leaves_the_stop_at_the_seats_unseen_and_the_vehicle_safe(iauv_mission,
                                                                                        iauv_trial):
    # Without the DVL the filter dead-reckons on its constant-velocity model, corrected by the panel
    # detections while the camera sees the panel: homing still reaches the docking waypoint and the push
    # seats the probes. But once the camera is too close to see the panel nothing measures the vehicle's
    # velocity, so the stop at the seats is not seen: the filter's forward speed stays where it was (0.29
    # m/s, sigma 0.57, with this seed), the docked-state estimate, which needs the vehicle still, never says
    # docked, and the push ends NOT_SEATED although the probes are seated in truth. (With the 0.3 m/s^2
    # model of earlier versions the panel detections corrected the dead reckoning less, the vehicle missed
    # the docking waypoint and the guard aborted homing: PANEL_LOST.)
    trial = iauv_trial(iauv_mission(DOCK, attempts=1), seed=2)
    trial.inject("sensor_dropout", {"sensor": "dvl"}, when_node_started="Approach", after_s=2.0)
    trace = trial.run()
    assert trace.status == "FAILURE"
    assert trace.failure_reasons == ["NOT_SEATED"]
    assert trace.outcomes("Homing") == ["SUCCESS"]
    assert trace.last_failure["node"] == "push"
    assert trace.last_failure["t_s"] > trace.first_time_s("Approach") + 2.0
    assert trial.fired[0][1].params["sensor"] == "dvl"
    assert trial.world["docked"]                       # seated in truth: the estimate could not see it
    assert abs(trial.vehicle.navigation.estimate().velocity_mps[0]) > 0.1
    assert_vehicle_safe(trial, trace)


def test_a_thruster_failure_aborts_the_mission_through_the_watchdog(iauv_trial):
    trial = iauv_trial(DOCK, seed=1)
    trial.inject("thruster_failure", {"thruster": 0}, when_node_started="Homing", after_s=1.0)
    trace = trial.run()
    assert trace.status == "FAILURE"
    assert trace.failure_reasons == ["THRUSTER_FAULT"]
    assert trace.last_failure["node"] == "watchdog"
    assert trace.statuses("Homing") == ["RUNNING", "HALTED"]
    assert trace.statuses("home") == ["RUNNING", "HALTED"]
    assert trial.world["failed_thrusters"]
    assert_vehicle_safe(trial, trace)


def test_the_mission_timeout_halts_the_tree_and_stops_the_vehicle(iauv_trial):
    trial = iauv_trial(DOCK, seed=1, timeout_s=6.0)
    trace = trial.run()
    assert trace.status == "FAILURE"
    assert trace.failure_reasons == ["MISSION_TIMEOUT"]
    assert trace.statuses("Approach") == ["RUNNING", "HALTED"]
    assert trace.statuses("Docking mission") == ["RUNNING", "HALTED"]
    assert abs(trial.summary["sim_time_s"] - 6.0) < 1e-6
    # Halting the approach cancelled its requests, then the runner stopped the vehicle.
    end_outputs = [method for method, _ in trace.end["outputs"]]
    assert ["motion.cancel", "go_to_approach_waypoint"] in trace.end["outputs"]
    assert end_outputs[-1] == "safe_stop"
    assert_vehicle_safe(trial, trace)
