"""The stack's arm service (stack/arm.py) through the vehicle interface: tool-point requests driven by the
vehicle's resolved-rate control (eq. 16), joint requests, their expiry and status, and the camera-to-arm
calibration from the jaw marker (eq. 12)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from iauv.executive.loader import load_mission
from iauv.executive.runner import MissionRunner
from iauv.tools.simulated import make_stub_vehicle
from iauv.vehicles.arm_kinematics import ArmKinematics

DOCKED = Path(__file__).parent / "data" / "scenarios" / "docked.yaml"


def initialised_vehicle(tmp_path: Path, seed: int = 1, calibrate: bool = False):
    """A docked stub vehicle whose arm a mission has initialised and put in the ready pose."""
    steps = ["initialise_arm: {}"]
    if calibrate:
        steps += ["move_joints: {pose: calibration}", "calibrate_camera: {views: 3}"]
    steps += ["move_joints: {pose: ready}"]
    path = tmp_path / "init.yaml"
    body = textwrap.indent("\n".join(f"- {s}" for s in steps), "    ")
    path.write_text("mission: init\ntree:\n  sequence:\n" + body + "\n")
    vehicle = make_stub_vehicle(seed, DOCKED)
    result = MissionRunner(load_mission(path), vehicle, np.random.default_rng([seed, 1]), seed=seed,
                           simulation=vehicle, timeout_s=120.0).run()
    assert result.succeeded, result.summary["failures"]
    return vehicle


def estimated_tool(vehicle) -> np.ndarray:
    return ArmKinematics(vehicle.arm.config()).fk(vehicle.arm.state().joint_positions_rad)[:3, 3]


def test_a_tool_request_renewed_every_tick_is_driven_by_the_vehicle_to_the_waypoint(tmp_path):
    vehicle = initialised_vehicle(tmp_path)
    start = estimated_tool(vehicle)
    target = start + np.array([0.0, 0.02, 0.03])
    assert vehicle.arm.goal_status("test") is None
    reached_after_s = None
    for tick in range(200):
        vehicle.arm.request_tool(target, "test")
        status = vehicle.arm.goal_status("test")
        if status.reached:
            reached_after_s = tick * 0.1
            break
        vehicle.advance(0.1)
    assert reached_after_s is not None and reached_after_s > 0.0
    assert status.kind == "tool" and status.position_error_m <= 0.002
    assert np.linalg.norm(estimated_tool(vehicle) - target) <= 0.002
    assert vehicle.arm.goal_status("someone else") is None


def test_an_arm_request_not_renewed_expires_and_the_arm_stops(tmp_path):
    vehicle = initialised_vehicle(tmp_path)
    target = estimated_tool(vehicle) + np.array([0.0, 0.0, 0.08])
    vehicle.arm.request_tool(target, "test")
    vehicle.advance(1.0)                     # renewed once only: it expired after 0.3 s
    q_stopped = np.asarray(vehicle.truth()["arm"]["q_true_rad"])
    vehicle.advance(1.0)
    assert np.allclose(vehicle.truth()["arm"]["q_true_rad"], q_stopped)
    assert np.linalg.norm(estimated_tool(vehicle) - target) > 0.02


def test_a_joint_request_reaches_the_pose_within_the_joint_tolerance(tmp_path):
    vehicle = initialised_vehicle(tmp_path)
    q_goal = np.asarray(vehicle.arm.config().stowed_q_rad)
    for _ in range(600):
        vehicle.arm.request_joints(q_goal, "test")
        if vehicle.arm.goal_status("test").reached:
            break
        vehicle.advance(0.1)
    status = vehicle.arm.goal_status("test")
    assert status.kind == "joints" and status.reached
    assert np.max(np.abs(vehicle.arm.state().joint_positions_rad - q_goal)) <= 0.01


def test_eq12_calibration_from_the_jaw_marker_lands_near_the_mounting_and_is_what_the_vehicle_reports(
        tmp_path):
    mounting = initialised_vehicle(tmp_path).arm.camera_calibration()
    vehicle = initialised_vehicle(tmp_path, calibrate=True)
    calibrated = vehicle.arm.camera_calibration()
    # The calibration inherits the hall readings' transmission error at the calibration pose (1-3 cm at
    # the tool, paper sec. VI): near the mounting, not equal to it.
    offset_m = np.linalg.norm(calibrated[:3, 3] - mounting[:3, 3])
    assert 0.0 < offset_m < 0.05
    assert np.allclose(calibrated[:3, :3] @ calibrated[:3, :3].T, np.eye(3), atol=1e-9)


def test_calibration_without_a_marker_view_is_refused(tmp_path):
    vehicle = initialised_vehicle(tmp_path)
    with pytest.raises(RuntimeError, match="no jaw-marker view"):
        vehicle.arm.calibrate_camera(since_s=vehicle.clock.now_s() + 1.0)
