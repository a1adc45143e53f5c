"""The arm behaviours (behaviours/arm_motion.py, arm_sensing.py) and the manipulation subtrees of
missions/lib/intervention.yaml on a stub vehicle that starts docked: arm initialisation, object detection,
waypoints (eqs. 15-16), valve turning, unplugging, plugging, stowing, and their failure reasons."""

from __future__ import annotations

import logging
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from iauv.executive import registry
from iauv.executive.runner import RunResult
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.simulated import SimulatedVehicle
from iauv.vehicles.arm_kinematics import load_arm_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import load_panel
from iauv.vehicles.stub.scenario import Fault

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).parent / "data"
DOCKED = DATA / "scenarios" / "docked.yaml"
STOWED = np.array(load_arm_config().stowed_q_rad)
PANEL = load_panel()


@pytest.fixture(scope="module")
def docked_work(tmp_path_factory) -> Path:
    """tests/data/manipulation/docked_work.yaml beside a copy of the bundled manipulation subtrees."""
    folder = tmp_path_factory.mktemp("docked_work")
    (folder / "lib").mkdir()
    shutil.copy(ROOT / "missions" / "lib" / "intervention.yaml", folder / "lib" / "intervention.yaml")
    shutil.copy(DATA / "manipulation" / "docked_work.yaml", folder / "docked_work.yaml")
    return folder / "docked_work.yaml"


def run_mission(path: Path, seed: int = 1, overrides: dict | None = None, faults: tuple = (),
                waypoints: list | None = None) -> tuple[RunResult, SimulatedVehicle]:
    """Run a mission from the docked start. ``waypoints`` collects, for every waypoint an arm behaviour
    reached (the run summary's ``arm_waypoints``, contacts left out), the true tool point's distance to the
    waypoint (m, from :class:`iauv.tools.observers.ArmWaypointObserver`, which the run assembly attaches)."""
    run = assemble(RunSpec(path, scenario=DOCKED, seed=seed, perception="model", overrides=overrides,
                           timeout_s=300.0))
    vehicle, runner = run.vehicle, run.runner
    for fault in faults:
        vehicle.inject(fault)
    result = runner.run()
    if waypoints is not None:
        waypoints.extend(w["true_error_m"] for w in result.summary["arm_waypoints"] if not w["contact"])
    return result, vehicle


def mission_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "m.yaml"
    path.write_text("mission: test\ntree:\n" + textwrap.indent(textwrap.dedent(body), "  "))
    return path


def reasons(result: RunResult) -> list[str]:
    return [f["reason"] for f in result.summary["failures"]]


# ---------------------------------------------------------------------------------------------------------


def test_docked_work_turns_the_valve_unplugs_and_replugs_the_stab_and_stows_the_arm(docked_work):
    result, vehicle = run_mission(docked_work)
    assert result.succeeded, result.summary["failures"]
    truth = vehicle.truth()
    assert truth["valve"]["turned"]
    assert truth["connector"]["plugged"] and not truth["connector"]["held"]
    assert truth["arm"]["initialised"]
    assert np.max(np.abs(np.asarray(truth["arm"]["q_true_rad"]) - STOWED)) < 0.05
    assert truth["docked"]


def test_waypoint_precision_with_visual_servoing_is_about_two_millimetres_and_worse_on_hall_alone(
        docked_work):
    servo: list[float] = []
    hall: list[float] = []
    for seed in (1, 2):
        assert run_mission(docked_work, seed, waypoints=servo)[0].succeeded
        unseen = Fault.make("detection_dropout", {"detector": "jaw_marker"})
        assert run_mission(docked_work, seed, faults=(unseen,), waypoints=hall)[0].succeeded
    servo_mm, hall_mm = 1000 * np.mean(servo), 1000 * np.mean(hall)
    message = (f"true tool-to-waypoint error: {servo_mm:.2f} mm mean with visual servoing, {hall_mm:.2f} mm "
               f"on the hall sensors alone (paper: 2 mm mean between the estimate and the waypoint)")
    assert len(servo) >= 16 and len(hall) >= 16, message
    # 3.5 mm: the stereo pair's intrinsic calibration errors (cameras.yaml) bias the jaw marker (solved from
    # its corners) and the valve (triangulated) differently, about 1 mm more than with an exact pair (1.9 mm).
    assert servo_mm <= 3.5, message
    assert hall_mm >= 1.5 * servo_mm and hall_mm > 4.0, message      # measured: 3.2 and 6.4 mm


def test_require_servoing_fails_with_no_servoing_before_touching_the_valve(docked_work):
    unseen = Fault.make("detection_dropout", {"detector": "jaw_marker"})
    result, vehicle = run_mission(docked_work, overrides={"require_servoing": True}, faults=(unseen,))
    assert not result.succeeded
    assert reasons(result) == ["NO_SERVOING"]
    assert result.summary["failures"][0]["node"] == "Servo check before the valve"
    assert vehicle.truth()["valve"]["angle_rad"] == 0.0


def test_without_servoing_the_work_goes_on_on_the_hall_sensors_with_a_warning(caplog, docked_work):
    unseen = Fault.make("detection_dropout", {"detector": "jaw_marker"})
    with caplog.at_level(logging.WARNING, logger="iauv.mission"):
        result, vehicle = run_mission(docked_work, faults=(unseen,))
    assert result.succeeded
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("jaw marker not seen" in w for w in warnings)
    assert vehicle.truth()["connector"]["plugged"]


def test_a_stuck_valve_fails_the_turn_after_the_arm_has_retreated(docked_work):
    result, vehicle = run_mission(docked_work, faults=(Fault.make("valve_stuck"),))
    assert reasons(result) == ["VALVE_STUCK"]
    truth = vehicle.truth()
    assert truth["valve"]["angle_rad"] == 0.0
    # Retreated to the pre-manipulation waypoint, 10 cm in front of the valve.
    valve_x = PANEL.valve.position_m[0]
    assert truth["arm"]["tool_in_panel_m"][0] == pytest.approx(valve_x - 0.10, abs=0.01)


def test_arm_behaviours_refuse_an_uninitialised_arm(tmp_path):
    path = mission_file(tmp_path, """
        move_arm_to: {object: valve, offset_m: -0.1}
    """)
    result, _ = run_mission(path)
    assert reasons(result) == ["ARM_NOT_INITIALISED"]


def test_move_arm_to_an_object_never_detected_fails_not_detected(tmp_path):
    path = mission_file(tmp_path, """
        sequence:
          - initialise_arm: {}
          - move_arm_to: {object: valve, offset_m: -0.1}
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
    expected = np.asarray(PANEL.valve.position_m) - [0.08, 0.0, 0.0]
    assert np.linalg.norm(np.asarray(vehicle.truth()["arm"]["tool_in_panel_m"]) - expected) < 0.006


def test_move_arm_to_times_out_with_waypoint_not_reached(tmp_path):
    path = mission_file(tmp_path, """
        sequence:
          - initialise_arm: {}
          - detect_objects: {objects: [connector]}
          - move_arm_to: {object: connector, offset_m: -0.1, timeout_s: 0.5}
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
    names = {"initialise_arm", "move_joints", "move_arm_to", "move_along_tool", "rotate_jaw", "set_jaw",
             "stow_arm", "detect_objects", "wait_for_detection", "check_servoing", "check_valve_angle",
             "set_detectors"}
    assert names <= set(registry.behaviours())
    for name in names:
        described = registry.describe(name)
        assert described["summary"]
        assert all(p["description"] for p in described["parameters"].values()), name


def test_the_same_seed_gives_the_same_manipulation_bit_for_bit(docked_work):
    first, vehicle_a = run_mission(docked_work, seed=5)
    second, vehicle_b = run_mission(docked_work, seed=5)
    assert first.summary["sim_time_s"] == second.summary["sim_time_s"]
    assert vehicle_a.truth()["arm"] == vehicle_b.truth()["arm"]
    assert vehicle_a.truth()["valve"] == vehicle_b.truth()["valve"]
