"""The stub's intervention world (vehicles/stub/intervention.py): the valve, the hot stab, the visual-servo
joint estimate and the stereo detections, driven with the true joint angles (no behaviours)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from iauv.controllers.joint_space import joint_rates
from iauv.geometry import inv_T
from iauv.tools.simulated import SimulatedVehicle, make_stub_vehicle
from iauv.vehicles.hal import DetectionKind, MotionRequest, RequestKind, axes_mask
from iauv.vehicles.layout import load_panel
from iauv.vehicles.stub.scenario import Fault

DATA = Path(__file__).parent / "data" / "scenarios"
DOCKED = DATA / "docked.yaml"
PANEL = load_panel()
VALVE_P = np.asarray(PANEL.valve.position_m)
SEAT_P = np.asarray(PANEL.connector.position_m)
X_P = np.array([1.0, 0.0, 0.0])
GRASP_P = SEAT_P - 0.05 * X_P                  # intervention.yaml world.grasp_offset_m
DT_S = 0.1


def docked_vehicle(seed: int = 1, perception: str = "model") -> SimulatedVehicle:
    """A vehicle that starts seated and pushes until it estimates it is docked (it maps the panel first)."""
    vehicle = make_stub_vehicle(seed, DOCKED, perception=perception)
    for _ in range(100):
        run(vehicle, 0.1)
        if vehicle.docked():
            break
    run(vehicle, 5.0)          # the pitch hold levels the vehicle in the seats (within a degree when docked)
    assert vehicle.docked() and vehicle.world.docked
    return vehicle


def run(vehicle: SimulatedVehicle, seconds: float, qdot: list[float] | None = None) -> None:
    """Advance while pushing into the dock, level (as hold_docked does), optionally commanding the joints."""
    for _ in range(round(seconds / DT_S)):
        vehicle.motion.request(MotionRequest(RequestKind.WRENCH, (35.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                                             axes_mask("x"), requester="test", stamp_s=vehicle.now_s(),
                                             expiry_s=0.3))
        vehicle.motion.request(MotionRequest(RequestKind.POSE, (0.0,) * 6, axes_mask("pitch"),
                                             requester="test", stamp_s=vehicle.now_s(), expiry_s=0.3))
        if qdot is not None:
            vehicle.arm.request_joint_velocities(np.asarray(qdot, dtype=float), "test")
        vehicle.advance(DT_S)


def tool_P(vehicle: SimulatedVehicle) -> np.ndarray:
    return vehicle.intervention.T_panel_tool()[:3, 3]


def drive_tool(vehicle: SimulatedVehicle, point_P, max_s: float = 40.0, jaw_rad: float | None = None,
               check: bool = True) -> None:
    """Move the tool point to ``point_P`` (panel frame) with the true kinematics and joint angles (the jaw
    rotation to ``jaw_rad`` if given); ``check``: assert that it got there."""
    iv = vehicle.intervention
    T_P_base = iv.T_panel_body() @ iv.T_body_base
    target = (inv_T(T_P_base) @ np.append(np.asarray(point_P, dtype=float), 1.0))[:3]
    q_target = iv.arm.kin.ik(target, iv.arm.q_true_rad, jaw_angle_rad=jaw_rad)
    for _ in range(round(max_s / DT_S)):
        qdot, done = joint_rates(iv.arm.q_true_rad, q_target, DT_S, 1.0, 0.002, iv.arm_cfg)
        if done:
            break
        run(vehicle, DT_S, qdot)
    run(vehicle, DT_S, [0.0] * 4)
    if check:
        assert np.linalg.norm(tool_P(vehicle) - point_P) < 0.005


def set_jaw(vehicle: SimulatedVehicle, closed: bool) -> None:
    vehicle.arm.set_jaw(closed)
    run(vehicle, 2.0)


def rotate_jaw(vehicle: SimulatedVehicle, radps: float, seconds: float) -> float:
    """Turn the jaw; returns how far the true joint 4 turned."""
    q4 = vehicle.intervention.arm.q_true_rad[3]
    run(vehicle, seconds, [0.0, 0.0, 0.0, radps])
    run(vehicle, DT_S, [0.0] * 4)
    return float(vehicle.intervention.arm.q_true_rad[3] - q4)


def grasp_and_unplug(vehicle: SimulatedVehicle) -> None:
    drive_tool(vehicle, GRASP_P)
    set_jaw(vehicle, True)
    drive_tool(vehicle, GRASP_P - 0.12 * X_P)


# ---------------------------------------------------------------------------------------------------------
# The valve


def test_valve_turns_with_the_jaw_only_when_the_tool_is_engaged():
    vehicle = docked_vehicle()
    drive_tool(vehicle, VALVE_P - 0.03 * X_P)        # 3 cm short: beyond the 12 mm engage tolerance
    assert rotate_jaw(vehicle, 0.3, 1.5) > 0.4
    assert vehicle.truth()["valve"]["angle_rad"] == 0.0
    drive_tool(vehicle, VALVE_P)
    turned = rotate_jaw(vehicle, 0.3, 1.5)
    assert turned > 0.4
    assert vehicle.truth()["valve"]["angle_rad"] == pytest.approx(turned, abs=1e-9)
    assert not vehicle.truth()["valve"]["turned"]


def test_valve_stops_at_a_quarter_turn_and_holds_the_jaw_there():
    vehicle = docked_vehicle()
    drive_tool(vehicle, VALVE_P)
    turned = rotate_jaw(vehicle, 0.5, 5.0)           # 2.5 rad asked for
    valve = vehicle.truth()["valve"]
    assert valve["angle_rad"] == pytest.approx(PANEL.valve.turn_angle_rad)
    assert valve["turned"]
    assert turned == pytest.approx(math.pi / 2, abs=0.02)


def test_stuck_valve_stalls_the_jaw_until_the_fault_is_cleared():
    vehicle = docked_vehicle()
    drive_tool(vehicle, VALVE_P)
    fault = Fault.make("valve_stuck")
    vehicle.inject(fault)
    assert vehicle.truth()["valve"]["stuck"]
    assert not any(f.kind == "valve_stuck" for f in vehicle.world.active_faults)   # the valve holds it ...
    assert any(f["kind"] == "valve_stuck" for f in vehicle.truth()["active_faults"])  # ... the truth lists it
    assert rotate_jaw(vehicle, 0.3, 1.0) == pytest.approx(0.0, abs=1e-9)
    assert vehicle.truth()["valve"]["angle_rad"] == 0.0
    vehicle.clear(fault)
    assert rotate_jaw(vehicle, 0.3, 1.0) > 0.2
    assert vehicle.truth()["valve"]["angle_rad"] > 0.2


def test_a_scenario_valve_stuck_fault_also_holds_the_valve():
    vehicle = make_stub_vehicle(1, DATA / "valve_stuck.yaml")
    vehicle.advance(0.1)
    assert vehicle.truth()["valve"]["stuck"]


# ---------------------------------------------------------------------------------------------------------
# The hot stab


def test_hot_stab_unplugs_only_when_grasped_and_pulled_beyond_the_unplug_distance():
    vehicle = docked_vehicle()
    drive_tool(vehicle, GRASP_P)
    set_jaw(vehicle, True)
    conn = vehicle.truth()["connector"]
    assert conn["held"] and conn["plugged"]
    drive_tool(vehicle, GRASP_P - 0.04 * X_P)        # half way out: still in the receptacle
    conn = vehicle.truth()["connector"]
    assert conn["state"] == "in_funnel" and not conn["plugged"]
    assert conn["offset_from_seat_m"] == pytest.approx([-0.04, 0.0, 0.0], abs=0.004)
    drive_tool(vehicle, GRASP_P - 0.12 * X_P)
    conn = vehicle.truth()["connector"]
    assert conn["state"] == "free" and conn["held"]
    # A free stab moves with the tool, sideways too (its grasp offset turning with the jaw, which the 4-DoF
    # arm does not hold: within a centimetre of the tool's own displacement).
    before, tool_before = np.asarray(conn["in_panel_m"]), tool_P(vehicle)
    drive_tool(vehicle, GRASP_P - 0.12 * X_P + np.array([0.0, 0.0, -0.05]))
    after = np.asarray(vehicle.truth()["connector"]["in_panel_m"])
    assert tool_P(vehicle) - tool_before == pytest.approx([0.0, 0.0, -0.05], abs=0.005)
    assert np.linalg.norm((after - before) - (tool_P(vehicle) - tool_before)) < 0.01


def test_closing_the_jaw_away_from_the_handle_grasps_nothing():
    vehicle = docked_vehicle()
    drive_tool(vehicle, GRASP_P - 0.03 * X_P)        # 3 cm off the grasp point (tolerance 1.5 cm)
    set_jaw(vehicle, True)
    drive_tool(vehicle, GRASP_P - 0.12 * X_P)
    conn = vehicle.truth()["connector"]
    assert conn["plugged"] and not conn["held"]


@pytest.mark.parametrize("lateral_m", [0.0, 0.015])
def test_free_stab_within_the_funnel_radius_is_guided_in_and_stays_plugged_when_released(lateral_m):
    vehicle = docked_vehicle()
    grasp_and_unplug(vehicle)
    side = np.array([0.0, lateral_m, 0.0])
    drive_tool(vehicle, GRASP_P - 0.12 * X_P + side)
    drive_tool(vehicle, GRASP_P + 0.02 * X_P + side, max_s=15.0, check=False)    # 2 cm past the seat
    conn = vehicle.truth()["connector"]
    assert conn["plugged"] and conn["held"]
    assert conn["offset_from_seat_m"] == pytest.approx([0.0, 0.0, 0.0], abs=0.004)   # on the axis
    # The stab bottomed out: the arm stopped with the tool short of where it was sent.
    assert tool_P(vehicle)[0] < GRASP_P[0] + 0.01
    set_jaw(vehicle, False)
    drive_tool(vehicle, GRASP_P - 0.10 * X_P)
    conn = vehicle.truth()["connector"]
    assert conn["plugged"] and not conn["held"]


def test_free_stab_off_the_funnel_by_more_than_its_radius_hits_the_face_and_stalls_the_arm():
    vehicle = docked_vehicle()
    grasp_and_unplug(vehicle)
    side = np.array([0.0, PANEL.connector.receptacle_mouth_radius_m + 0.01, 0.0])
    drive_tool(vehicle, GRASP_P - 0.12 * X_P + side)
    with pytest.raises(AssertionError):
        drive_tool(vehicle, GRASP_P + side, max_s=10.0)
    conn = vehicle.truth()["connector"]
    assert conn["state"] == "free" and not conn["plugged"]
    # The stab's tip stopped at the mouth's plane: one unplug distance out of the seat.
    assert conn["offset_from_seat_m"][0] == pytest.approx(-PANEL.connector.unplug_distance_m, abs=0.006)


def test_a_released_free_stab_is_dropped_and_lost():
    vehicle = docked_vehicle()
    grasp_and_unplug(vehicle)
    set_jaw(vehicle, False)
    conn = vehicle.truth()["connector"]
    assert conn["state"] == "dropped" and not conn["held"] and not conn["plugged"]
    drive_tool(vehicle, GRASP_P)
    set_jaw(vehicle, True)
    assert not vehicle.truth()["connector"]["held"]


def test_a_held_stab_travels_with_the_vehicle():
    vehicle = docked_vehicle()
    grasp_and_unplug(vehicle)
    before = np.asarray(vehicle.truth()["connector"]["position_m"])
    state = vehicle.world.state
    moved = state.eta.copy()
    moved[:3] += [-2.0, 0.5, 0.0]
    vehicle.world.teleport(type(state)(moved, np.zeros(6)))
    vehicle.advance(DT_S)
    after = np.asarray(vehicle.truth()["connector"]["position_m"])
    assert np.linalg.norm(after - before - [-2.0, 0.5, 0.0]) < 0.02


# ---------------------------------------------------------------------------------------------------------
# The arm as the vehicle's software sees it


def initialise(vehicle: SimulatedVehicle) -> None:
    """Drive every joint against its initialisation limit and zero the encoders."""
    cfg = vehicle.intervention.arm_cfg
    direction = [-1.0 if j.init_limit == "lower" else 1.0 for j in cfg.joints]
    qdot = np.asarray(direction) * [0.3, 0.3, 0.3, 0.6]
    run(vehicle, 8.0, qdot)
    vehicle.arm.state()
    run(vehicle, 0.3, qdot)
    assert all(vehicle.arm.state().at_limits)        # driven, the counts stood still: at the limits
    vehicle.arm.set_zero()


def test_a_driven_joint_is_not_at_a_limit_while_its_counts_change():
    vehicle = docked_vehicle()
    run(vehicle, 1.0, [0.0, 0.1, 0.0, 0.0])           # joint 2 moves, the others are not driven
    assert vehicle.arm.state().at_limits == (False, False, False, False)


def test_hall_readings_are_meaningless_until_initialised_then_near_the_truth():
    vehicle = docked_vehicle()
    q_true = vehicle.intervention.arm.q_true_rad
    assert np.max(np.abs(vehicle.arm.state().joint_positions_rad - q_true)) > 0.05
    initialise(vehicle)
    state = vehicle.arm.state()
    assert state.initialised
    assert np.max(np.abs(state.joint_positions_rad - vehicle.intervention.arm.q_true_rad)) < math.radians(3)


def _servo_errors(vehicle: SimulatedVehicle) -> tuple[float, float]:
    """Tool position error (m) of the corrected estimate and of the hall readings alone, in the left stereo
    camera's frame, where the objects to manipulate are detected (eq. 15): the stack's estimate through the
    camera-to-arm transform it uses, the truth through the camera's true mount (which differs from the
    nominal one by the pair's mounting error, cameras.yaml)."""
    iv = vehicle.intervention
    state = vehicle.arm.state()
    true = (iv.T_camera_base @ iv.arm.T_base_tool())[:3, 3]
    kin = vehicle.stack.arm.kin
    T_camera_base = inv_T(vehicle.stack.arm.camera_calibration())
    return (float(np.linalg.norm((T_camera_base @ kin.fk(state.joint_positions_rad))[:3, 3] - true)),
            float(np.linalg.norm((T_camera_base @ kin.fk(state.hall_positions_rad))[:3, 3] - true)))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_jaw_marker_detections_correct_the_hall_readings(seed):
    vehicle = docked_vehicle(seed)
    initialise(vehicle)
    drive_tool(vehicle, VALVE_P - 0.10 * X_P, jaw_rad=0.0)   # jaw marker facing the camera
    vehicle.perception.enable(DetectionKind.JAW_MARKER, True)
    run(vehicle, 2.0)
    assert vehicle.stack.arm.servo_updates >= 3
    servo, hall = _servo_errors(vehicle)
    # Within 5 mm: the marker views carry the stereo pair's intrinsic calibration error (about 3 mm at this
    # range, tests/test_camera_calibration.py), which the valve and connector detections share.
    assert servo < 0.005
    assert servo < hall


def test_a_dropped_out_jaw_marker_detector_leaves_the_hall_readings_uncorrected():
    vehicle = docked_vehicle()
    vehicle.inject(Fault.make("detection_dropout", {"detector": "jaw_marker"}))
    initialise(vehicle)
    drive_tool(vehicle, VALVE_P - 0.10 * X_P, jaw_rad=0.0)
    vehicle.perception.enable(DetectionKind.JAW_MARKER, True)
    run(vehicle, 2.0)
    assert vehicle.stack.arm.servo_updates == 0
    assert vehicle.perception.latest(DetectionKind.JAW_MARKER) is None
    state = vehicle.arm.state()
    assert np.array_equal(state.joint_positions_rad, state.hall_positions_rad)


# ---------------------------------------------------------------------------------------------------------
# Detections


def test_only_enabled_stereo_kinds_are_detected_and_a_blackout_hides_them():
    vehicle = docked_vehicle()
    vehicle.perception.enable(DetectionKind.CONNECTOR, True)
    run(vehicle, 2.0)
    assert vehicle.perception.latest(DetectionKind.CONNECTOR) is not None
    assert vehicle.perception.latest(DetectionKind.VALVE) is None
    vehicle.perception.enable(DetectionKind.VALVE, True)
    vehicle.inject(Fault.make("camera_blackout", {"camera": "stereo"}))
    run(vehicle, 2.0)
    assert vehicle.perception.latest(DetectionKind.VALVE) is None


def test_modelled_valve_detection_reports_the_turned_angle():
    vehicle = docked_vehicle()
    drive_tool(vehicle, VALVE_P)
    rotate_jaw(vehicle, 0.5, 5.0)
    drive_tool(vehicle, VALVE_P - 0.10 * X_P)
    vehicle.perception.enable(DetectionKind.VALVE, True)
    run(vehicle, 3.0)
    det = vehicle.perception.latest(DetectionKind.VALVE)
    assert det is not None and det.extras["valve_angle_rad"] == pytest.approx(math.pi / 2)


def test_images_mode_finds_the_valve_the_panel_marker_and_the_jaw_marker():
    from iauv.perception.markers import T_panel_marker

    vehicle = make_stub_vehicle(1, DOCKED, perception="images")
    vehicle.perception.enable(DetectionKind.PANEL, False)     # no front-camera rendering: faster
    run(vehicle, 5.0)                                   # seated, and levelled by the pitch hold
    iv = vehicle.intervention
    drive_tool(vehicle, np.array([0.16, 0.0, 0.88]))   # the ready pose: between valve and connector
    kinds = {DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER}
    for kind in kinds:
        vehicle.perception.enable(kind, True)
    t0 = vehicle.now_s()
    run(vehicle, 0.5)                                   # one stereo frame at least (3 Hz)
    found = {k: vehicle.perception.latest(k) for k in kinds}
    assert all(d is not None and d.t_s > t0 for d in found.values())
    assert found[DetectionKind.VALVE].extras["valve_angle_rad"] == 0.0
    T_P_left = iv.T_panel_body() @ iv.T_body_left
    marker_P = (T_P_left @ found[DetectionKind.CONNECTOR].T_camera_object)[:3, 3]
    assert np.linalg.norm(marker_P - T_panel_marker(PANEL)[:3, 3]) < 0.005
    valve_P = (T_P_left @ found[DetectionKind.VALVE].T_camera_object)[:3, 3]
    assert np.linalg.norm(valve_P - VALVE_P) < 0.005
    vehicle.inject(Fault.make("camera_blackout", {"camera": "stereo"}))
    assert vehicle.devices.capture("stereo", sorted(kinds, key=lambda k: k.value)) == []


def test_truth_reports_the_valve_the_connector_and_the_arm():
    vehicle = docked_vehicle()
    truth = vehicle.truth()
    assert truth["valve"] == {"angle_rad": 0.0, "turned": False, "stuck": False}
    assert truth["connector"]["plugged"] and not truth["connector"]["held"]
    assert truth["connector"]["in_panel_m"] == pytest.approx(SEAT_P.tolist())
    assert len(truth["arm"]["q_true_rad"]) == 4 and len(truth["arm"]["tool_position_m"]) == 3


def test_an_injected_valve_stuck_with_a_duration_clears_after_it():
    # A node-triggered fault reaches the vehicle through inject(): its duration_s is counted there too.
    vehicle = docked_vehicle()
    drive_tool(vehicle, VALVE_P)
    vehicle.inject(Fault.make("valve_stuck", duration_s=1.5))
    assert vehicle.truth()["valve"]["stuck"]
    assert rotate_jaw(vehicle, 0.3, 1.0) == pytest.approx(0.0, abs=1e-9)
    vehicle.advance(0.6)
    assert not vehicle.truth()["valve"]["stuck"]
    assert rotate_jaw(vehicle, 0.3, 1.0) > 0.2
