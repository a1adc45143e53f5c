"""The manipulation behaviours (behaviours/manipulation.py) on a stub vehicle that starts docked: arm
initialisation, object detection, waypoints (eqs. 15-16), valve turning, unplugging, plugging, stowing, and
their failure reasons."""

from __future__ import annotations

import logging
import textwrap
from pathlib import Path

import numpy as np
import pytest

import iauv.behaviours.manipulation as manipulation  # registers the behaviours
from iauv.executive import registry
from iauv.executive.loader import load_mission
from iauv.executive.runner import MissionRunner, RunResult
from iauv.tools.simulated import SimulatedVehicle, make_stub_vehicle
from iauv.vehicles.arm_kinematics import load_arm_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.stub.scenario import Fault

DATA = Path(__file__).parent / "data"
DOCKED = DATA / "scenarios" / "docked.yaml"
DOCKED_WORK = DATA / "manipulation" / "docked_work.yaml"
STOWED = np.array(load_arm_config().stowed_q_rad)


def run_mission(path: Path, seed: int = 1, overrides: dict | None = None, faults: tuple = (),
                waypoints: list | None = None) -> tuple[RunResult, SimulatedVehicle]:
    """Run a mission from the docked start. ``waypoints`` collects, for every waypoint an arm behaviour
    reaches, the true tool point's distance to the commanded waypoint (m)."""
    vehicle = make_stub_vehicle(seed, DOCKED)
    for fault in faults:
        vehicle.inject(fault)
    runner = MissionRunner(load_mission(path, overrides=overrides), vehicle, np.random.default_rng([seed, 1]),
                           seed=seed, simulation=vehicle, timeout_s=300.0)
    if waypoints is not None:
        seen: dict[int, int] = {}

        def observe(info) -> None:
            for node in info.root.iterate():
                if isinstance(node, manipulation.ArmBehaviour):
                    log = node.reached_log
                    while seen.get(id(node), 0) < len(log):
                        entry = log[seen.get(id(node), 0)]
                        seen[id(node)] = seen.get(id(node), 0) + 1
                        true = vehicle.intervention.arm.T_base_tool()[:3, 3]
                        waypoints.append(float(np.linalg.norm(true - np.asarray(entry["target_base_m"]))))

        runner.add_observer(observe)
    return runner.run(), vehicle


def mission_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "m.yaml"
    path.write_text("mission: test\ntree:\n" + textwrap.indent(textwrap.dedent(body), "  "))
    return path


def reasons(result: RunResult) -> list[str]:
    return [f["reason"] for f in result.summary["failures"]]


# ---------------------------------------------------------------------------------------------------------


def test_docked_work_turns_the_valve_unplugs_and_replugs_the_stab_and_stows_the_arm():
    result, vehicle = run_mission(DOCKED_WORK)
    assert result.succeeded, result.summary["failures"]
    truth = vehicle.truth()
    assert truth["valve"]["turned"]
    assert truth["connector"]["plugged"] and not truth["connector"]["held"]
    assert truth["arm"]["initialised"]
    assert np.max(np.abs(np.asarray(truth["arm"]["q_true_rad"]) - STOWED)) < 0.05
    assert truth["docked"]


def test_waypoint_precision_with_visual_servoing_is_about_two_millimetres_and_worse_on_hall_alone():
    servo: list[float] = []
    hall: list[float] = []
    for seed in (1, 2):
        assert run_mission(DOCKED_WORK, seed, waypoints=servo)[0].succeeded
        unseen = Fault.make("detection_dropout", {"detector": "jaw_marker"})
        assert run_mission(DOCKED_WORK, seed, faults=(unseen,), waypoints=hall)[0].succeeded
    servo_mm, hall_mm = 1000 * np.mean(servo), 1000 * np.mean(hall)
    message = (f"true tool-to-waypoint error: {servo_mm:.2f} mm mean with visual servoing, {hall_mm:.2f} mm "
               f"on the hall sensors alone (paper: 2 mm mean between the estimate and the waypoint)")
    assert len(servo) >= 16 and len(hall) >= 16, message
    assert servo_mm <= 2.5, message
    assert hall_mm >= 2.0 * servo_mm and hall_mm > 4.0, message


def test_require_servoing_fails_with_no_servoing_before_touching_the_valve():
    unseen = Fault.make("detection_dropout", {"detector": "jaw_marker"})
    result, vehicle = run_mission(DOCKED_WORK, overrides={"require_servoing": True}, faults=(unseen,))
    assert not result.succeeded
    assert reasons(result) == ["NO_SERVOING"]
    assert result.summary["failures"][0]["node"] == "Turn valve"
    assert vehicle.truth()["valve"]["angle_rad"] == 0.0


def test_without_servoing_the_work_goes_on_on_the_hall_sensors_with_a_warning(caplog):
    unseen = Fault.make("detection_dropout", {"detector": "jaw_marker"})
    with caplog.at_level(logging.WARNING, logger="iauv.mission"):
        result, vehicle = run_mission(DOCKED_WORK, faults=(unseen,))
    assert result.succeeded
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("jaw marker not seen" in w for w in warnings)
    assert vehicle.truth()["connector"]["plugged"]


def test_a_stuck_valve_fails_the_turn_after_the_arm_has_retreated():
    result, vehicle = run_mission(DOCKED_WORK, faults=(Fault.make("valve_stuck"),))
    assert reasons(result) == ["VALVE_STUCK"]
    truth = vehicle.truth()
    assert truth["valve"]["angle_rad"] == 0.0
    # Retreated to the pre-manipulation waypoint, 10 cm in front of the valve.
    valve_x = manipulation._PANEL.valve.position_m[0]
    assert truth["arm"]["tool_in_panel_m"][0] == pytest.approx(valve_x - 0.10, abs=0.01)


def test_arm_behaviours_refuse_an_uninitialised_arm(tmp_path):
    path = mission_file(tmp_path, """
        move_arm_to: {object: valve}
    """)
    result, _ = run_mission(path)
    assert reasons(result) == ["ARM_NOT_INITIALISED"]


def test_move_arm_to_an_object_never_detected_fails_not_detected(tmp_path):
    path = mission_file(tmp_path, """
        sequence:
          - initialise_arm: {}
          - move_arm_to: {object: valve}
    """)
    result, _ = run_mission(path)
    assert reasons(result) == ["NOT_DETECTED"]


def test_move_arm_to_reaches_the_waypoint_in_front_of_the_detected_valve(tmp_path):
    path = mission_file(tmp_path, """
        sequence:
          - initialise_arm: {}
          - detect_objects: {objects: [valve]}
          - move_arm_to: {object: valve, offset_m: -0.08}
    """)
    result, vehicle = run_mission(path)
    assert result.succeeded, result.summary["failures"]
    expected = np.asarray(manipulation._PANEL.valve.position_m) - [0.08, 0.0, 0.0]
    assert np.linalg.norm(np.asarray(vehicle.truth()["arm"]["tool_in_panel_m"]) - expected) < 0.006


def test_move_arm_to_times_out_with_waypoint_not_reached(tmp_path):
    path = mission_file(tmp_path, """
        sequence:
          - initialise_arm: {}
          - detect_objects: {objects: [connector]}
          - move_arm_to: {object: connector, offset_m: -0.1, move_timeout_s: 0.5}
    """)
    result, _ = run_mission(path)
    assert reasons(result) == ["WAYPOINT_NOT_REACHED"]


def test_detect_objects_fails_not_detected_in_a_stereo_blackout(tmp_path):
    path = mission_file(tmp_path, """
        detect_objects: {objects: [valve, connector], timeout_s: 3}
    """)
    blackout = Fault.make("camera_blackout", {"camera": "stereo"})
    result, _ = run_mission(path, faults=(blackout,))
    assert reasons(result) == ["NOT_DETECTED"]
    assert "valve, connector" in result.summary["failures"][0]["message"]


def test_initialise_arm_fails_when_the_limits_are_not_reached_in_time(tmp_path):
    path = mission_file(tmp_path, """
        initialise_arm: {timeout_s: 1.0}
    """)
    result, vehicle = run_mission(path)
    assert reasons(result) == ["ARM_INIT_FAILED"]
    assert not vehicle.arm.state().initialised


def test_set_detectors_switches_only_the_named_detectors_and_arm_behaviours_switch_theirs_off(tmp_path):
    path = mission_file(tmp_path, """
        sequence:
          - set_detectors: {panel: false, valve: true}
          - initialise_arm: {}
    """)
    result, vehicle = run_mission(path)
    assert result.succeeded
    enabled = {kind: vehicle.perception.enabled(kind) for kind in DetectionKind}
    assert enabled == {DetectionKind.PANEL: False, DetectionKind.VALVE: True, DetectionKind.CONNECTOR: False,
                       DetectionKind.JAW_MARKER: False}


def test_the_manipulation_behaviours_are_registered_with_described_parameters():
    names = {"initialise_arm", "detect_objects", "move_arm_to", "turn_valve", "unplug", "plug", "stow_arm",
             "set_detectors"}
    assert names <= set(registry.behaviours())
    for name in names:
        described = registry.describe(name)
        assert described["summary"]
        assert all(p["description"] for p in described["parameters"].values()), name


def test_the_same_seed_gives_the_same_manipulation_bit_for_bit():
    first, vehicle_a = run_mission(DOCKED_WORK, seed=5)
    second, vehicle_b = run_mission(DOCKED_WORK, seed=5)
    assert first.summary["sim_time_s"] == second.summary["sim_time_s"]
    assert vehicle_a.truth()["arm"] == vehicle_b.truth()["arm"]
    assert vehicle_a.truth()["valve"] == vehicle_b.truth()["valve"]
