"""Resolved-rate arm control (eq. 16), alone and closed around the stub arm with visual servoing."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from iauv.controllers.resolved_rate import ResolvedRateController, damped_pinv
from iauv.estimators.visual_servo import VisualServoJointEstimator, calibrate_T_base_camera
from iauv.geometry import inv_T, pose_to_T, transform_points
from iauv.vehicles.arm_kinematics import ArmKinematics, load_arm_config
from iauv.vehicles.layout import T_body_arm_base, T_body_stereo, load_layout, load_panel
from iauv.vehicles.stub.arm import StubArm

CFG = load_arm_config()
KIN = ArmKinematics(CFG)
TOL = CFG.resolved_rate.waypoint_tolerance_m
LAYOUT = load_layout()
T_BASE_CAMERA = inv_T(T_body_arm_base(LAYOUT)) @ T_body_stereo(LAYOUT, "left")


def test_damped_pinv_is_the_pseudo_inverse_away_from_singularities():
    J = KIN.position_jacobian(np.array(CFG.calibration_q_rad))[:, :3]
    assert damped_pinv(J, 0.04, 0.04) == pytest.approx(np.linalg.pinv(J))


def test_damped_pinv_stays_bounded_at_a_singularity():
    J = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1e-9]])
    D = damped_pinv(J, 0.04, 0.04)
    assert np.abs(D).max() < 1.0 / 0.04                      # the plain inverse would be 1e9
    assert D[:2, :2] == pytest.approx(np.eye(2), abs=2e-3)


def test_one_step_moves_the_tool_towards_the_target_along_the_error():
    ctrl = ResolvedRateController(KIN)
    q = np.array(CFG.calibration_q_rad)
    p0 = KIN.fk(q)[:3, 3]
    target = p0 + np.array([0.03, -0.02, 0.04])
    qdot = ctrl.update(q, target, dt_s=0.05)
    dp = KIN.position_jacobian(q) @ qdot
    cos = dp @ (target - p0) / (np.linalg.norm(dp) * np.linalg.norm(target - p0))
    assert cos > 0.99
    assert not ctrl.reached
    assert ctrl.position_error_m == pytest.approx(np.linalg.norm(target - p0))
    assert qdot[3] == 0.0                                    # no jaw target: the jaw rotation is held


def test_speed_limits_scale_the_whole_vector_and_keep_the_direction():
    ctrl = ResolvedRateController(KIN)
    q = np.array(CFG.calibration_q_rad)
    target = KIN.fk(q)[:3, 3] + np.array([0.0, 0.3, -0.2])  # far: the gain alone would exceed the maxima
    qdot = ctrl.update(q, target, dt_s=0.05)
    assert np.max(np.abs(qdot[:3]) / CFG.max_speed_radps[:3]) == pytest.approx(1.0)
    unscaled = np.linalg.pinv(KIN.position_jacobian(q)[:, :3]) @ (target - KIN.fk(q)[:3, 3])
    assert qdot[:3] / np.linalg.norm(qdot[:3]) == pytest.approx(unscaled / np.linalg.norm(unscaled), abs=1e-6)


def test_small_corrections_are_at_the_minimum_speed_or_zero():
    ctrl = ResolvedRateController(KIN)
    q = np.array(CFG.calibration_q_rad)
    qdot = ctrl.update(q, KIN.fk(q + [0.0, 0.0, 0.01, 0.0])[:3, 3], dt_s=0.05)
    assert qdot[2] == pytest.approx(CFG.min_speed_radps[2])
    assert set(np.abs(qdot[:3]).round(9)) <= {0.0, 0.06}


def test_within_tolerance_the_arm_is_stopped_and_the_waypoint_reached():
    ctrl = ResolvedRateController(KIN)
    q = np.array(CFG.calibration_q_rad)
    qdot = ctrl.update(q, KIN.fk(q)[:3, 3] + [0.0, 0.5 * TOL, 0.0], dt_s=0.05)
    assert ctrl.reached
    assert qdot == pytest.approx(np.zeros(4))


def test_a_joint_at_its_limit_is_not_driven_into_it_and_the_others_take_over():
    ctrl = ResolvedRateController(KIN)
    q = np.array([0.2, 0.0, 1.0, 0.0])                      # shoulder at its lower limit
    p0 = KIN.fk(q)[:3, 3]
    J = KIN.position_jacobian(q)
    target = p0 - 0.03 * J[:, 1] / np.linalg.norm(J[:, 1])  # straight "into" the shoulder's limit
    qdot = ctrl.update(q, target, dt_s=0.05)
    assert qdot[1] == 0.0
    assert np.any(qdot[[0, 2]] != 0.0)
    assert np.linalg.norm(target - (p0 + J @ qdot * 0.05)) < np.linalg.norm(target - p0)


def test_the_jaw_rotation_is_driven_to_a_target_angle():
    ctrl = ResolvedRateController(KIN)
    q = np.array(CFG.calibration_q_rad)
    p = KIN.fk(q)[:3, 3]
    assert ctrl.update(q, p, 0.05, jaw_angle_rad=1.0)[3] == pytest.approx(CFG.max_speed_radps[3])
    assert not ctrl.reached
    assert ctrl.update(q, p, 0.05, jaw_angle_rad=0.4)[3] == pytest.approx(0.4)   # proportional
    assert ctrl.update(q, p, 0.05, jaw_angle_rad=0.1)[3] == pytest.approx(0.2)   # raised to the minimum
    assert ctrl.update(q + [0, 0, 0, 0.095], p, 0.05, jaw_angle_rad=0.1)[3] == 0.0
    assert ctrl.reached
    # The jaw cannot turn through its +-180 deg limits: from 170 deg to -170 deg it goes back round.
    q[3] = np.radians(170.0)
    assert ctrl.update(q, p, 0.05, jaw_angle_rad=np.radians(-170.0))[3] < 0.0


# -------------------------------------------------------------------------------------------------------
# Closed loop around the stub arm

DT = 0.05
MARKER_EVERY = 4          # marker detections at 5 Hz, control at 20 Hz


def _marker_view(arm: StubArm, rng: np.random.Generator) -> np.ndarray:
    """A detection of the jaw marker: its true pose in the camera with ARMarker-like noise
    (0.5 mm, 0.3 deg per axis: about the paper's 0.9 mm mean repeatability)."""
    T = inv_T(T_BASE_CAMERA) @ arm.T_base_jaw_marker()
    return T @ pose_to_T(rng.normal(0.0, 0.0005, 3), rng.normal(0.0, 0.005, 3))


def _waypoints_base() -> list[tuple[str, np.ndarray]]:
    """The paper's waypoints (sec. VII) for the docked vehicle, in the arm base: valve pre-manipulation and
    manipulation, connector pre-manipulation, manipulation, unplug (8 cm back) and plug again."""
    panel = load_panel()
    T_base_body = inv_T(T_body_arm_base(LAYOUT))
    body_in_p = np.array([LAYOUT.docked_x_m, 0.0, 0.0])
    back = np.array([0.08, 0.0, 0.0])

    def base(p_panel) -> np.ndarray:
        return transform_points(T_base_body, np.asarray(p_panel) - body_in_p)[0]

    valve, conn = np.asarray(panel.valve.position_m), np.asarray(panel.connector.position_m)
    return [("valve pre", base(valve - back)), ("valve", base(valve)), ("valve pre", base(valve - back)),
            ("connector pre", base(conn - back)), ("connector", base(conn)),
            ("unplug", base(conn - back)), ("plug", base(conn))]


@lru_cache(maxsize=8)
def _mission(seed: int, visual_servo: bool) -> tuple[float, ...]:
    """Initialise, calibrate the camera (eq. 12), visit every waypoint; the true tool error per waypoint.

    The targets are what the camera's object detection gives (eq. 15: ^bM_o = ^bM_c ^cM_o with the
    calibrated ^bM_c, here without detection noise); the error is measured between the true tool point
    and the true object waypoint.
    """
    rng = np.random.default_rng(seed)
    arm = StubArm(CFG, rng)
    ctrl = ResolvedRateController(KIN)
    arm.drive_to_limits_and_zero(DT)
    est: VisualServoJointEstimator | None = None

    def drive(target: np.ndarray, timeout_s: float = 40.0) -> None:
        for k in range(round(timeout_s / DT)):
            q_hall = arm.read_encoders().hall_counts_rad
            if est is not None and k % MARKER_EVERY == 0:
                est.update(_marker_view(arm, rng), q_hall)
            q = est.joints(q_hall) if est is not None else q_hall
            qdot = ctrl.update(q, target, DT)
            if ctrl.reached:
                arm.set_joint_velocities(np.zeros(4))
                return
            arm.set_joint_velocities(qdot)
            arm.step(DT)
        raise AssertionError(f"waypoint {np.round(target, 3)} not reached in {timeout_s} s")

    drive(KIN.fk(CFG.calibration_q_rad)[:3, 3])
    T_base_camera_est = calibrate_T_base_camera(_marker_view(arm, rng), arm.read_encoders().hall_counts_rad,
                                                KIN, CFG.T_marker_ee())
    if visual_servo:
        est = VisualServoJointEstimator(KIN, T_base_camera_est, CFG.T_marker_ee())
    to_estimated_base = T_base_camera_est @ inv_T(T_BASE_CAMERA)
    errors = []
    for _, p_true in _waypoints_base():
        drive(transform_points(to_estimated_base, p_true)[0])
        errors.append(float(np.linalg.norm(arm.T_base_ee()[:3, 3] - p_true)))
    return tuple(errors)


def test_driving_the_stub_arm_reaches_every_waypoint_with_visual_servoing_at_the_papers_precision():
    errors = [e for seed in range(3) for e in _mission(seed, visual_servo=True)]
    assert len(errors) == 3 * len(_waypoints_base())
    assert np.mean(errors) <= 0.002                            # paper: 2 mm mean
    assert np.max(errors) < 0.005


def test_with_hall_sensors_alone_the_waypoints_are_clearly_missed():
    vs = [e for seed in range(3) for e in _mission(seed, visual_servo=True)]
    hall = [e for seed in range(3) for e in _mission(seed, visual_servo=False)]
    assert np.mean(hall) > 0.0035
    assert np.mean(hall) > 2.5 * np.mean(vs)
