"""Visual-servo joint correction from the jaw marker (eqs. 12-14)."""

from __future__ import annotations

import numpy as np
import pytest

from iauv.estimators.visual_servo import (
    VisualServoJointEstimator,
    calibrate_T_base_camera,
    ee_from_marker,
    joint_offsets,
    joints_from_marker,
)
from iauv.geometry import inv_T, pose_to_T
from iauv.vehicles.arm_kinematics import ArmKinematics, UnreachableError, load_arm_config
from iauv.vehicles.layout import T_body_arm_base, T_body_stereo, load_layout
from iauv.vehicles.stub.arm import StubArm

CFG = load_arm_config()
KIN = ArmKinematics(CFG)
T_MARKER_EE = CFG.T_marker_ee()
T_BASE_CAMERA = inv_T(T_body_arm_base(load_layout())) @ T_body_stereo(load_layout(), "left")


def marker_view(T_base_marker: np.ndarray, rng: np.random.Generator | None = None,
                position_std_m: float = 0.0005, angle_std_rad: float = 0.005) -> np.ndarray:
    """``^cM_m`` as a detector would report it: the true marker pose in the camera, with small noise
    (the paper's ARMarker repeatability is 0.9 mm mean)."""
    T = inv_T(T_BASE_CAMERA) @ T_base_marker
    if rng is not None:
        T = T @ pose_to_T(rng.normal(0.0, position_std_m, 3), rng.normal(0.0, angle_std_rad, 3))
    return T


def test_calibration_eq12_recovers_the_camera_from_one_exact_view():
    q = np.array(CFG.calibration_q_rad)
    T_cm = marker_view(KIN.fk(q) @ CFG.T_ee_marker())
    assert calibrate_T_base_camera(T_cm, q, KIN, T_MARKER_EE) == pytest.approx(T_BASE_CAMERA, abs=1e-12)


def test_eq13_maps_a_marker_view_back_to_the_end_effector_pose():
    q = np.radians([10, 30, 35, 40])
    T_cm = marker_view(KIN.fk(q) @ CFG.T_ee_marker())
    assert ee_from_marker(T_BASE_CAMERA, T_cm, T_MARKER_EE) == pytest.approx(KIN.fk(q), abs=1e-12)


@pytest.mark.parametrize("q_deg", [[14, 31, 31, 0], [-14, 18, 50, 90], [0, 30, 45, -170], [-60, 60, 20, 30]])
def test_joints_from_marker_recover_all_four_joints(q_deg):
    q = np.radians(q_deg)
    T_cm = marker_view(KIN.fk(q) @ CFG.T_ee_marker())
    q_est = joints_from_marker(T_BASE_CAMERA, T_cm, T_MARKER_EE, KIN, q + 0.03)
    assert q_est == pytest.approx(q, abs=1e-9)


def test_joints_from_marker_rejects_a_view_out_of_reach():
    T_cm = marker_view(pose_to_T([2.0, 0.0, 0.0], [0.0, 0.0, 0.0]))
    with pytest.raises(UnreachableError):
        joints_from_marker(T_BASE_CAMERA, T_cm, T_MARKER_EE, KIN, np.array(CFG.calibration_q_rad))


def test_joint_offsets_eq14_are_estimate_minus_internal_with_the_jaw_wrapped():
    off = joint_offsets([0.5, 0.2, 1.0, 3.1], [0.45, 0.25, 1.0, -3.1])
    assert off == pytest.approx([0.05, -0.05, 0.0, 6.2 - 2 * np.pi])


def test_the_estimator_uses_hall_readings_alone_until_the_first_detection():
    est = VisualServoJointEstimator(KIN, T_BASE_CAMERA, T_MARKER_EE)
    q_hall = np.array([0.1, 0.2, 0.3, 0.4])
    assert not est.has_offsets
    assert est.joints(q_hall) == pytest.approx(q_hall)


def test_the_estimator_recovers_an_injected_hall_bias_from_noisy_marker_views():
    rng = np.random.default_rng(11)
    bias = np.array([0.03, -0.025, 0.02, 0.15])
    est = VisualServoJointEstimator(KIN, T_BASE_CAMERA, T_MARKER_EE)
    errs_hall, errs_vs, offsets = [], [], []
    for _ in range(30):
        q_true = np.radians([14, 31, 31, 0]) + rng.uniform(-0.1, 0.1, 4)
        q_hall = q_true + bias
        est.update(marker_view(KIN.fk(q_true) @ CFG.T_ee_marker(), rng), q_hall)
        offsets.append(est.offsets)
        # Each view: a few mrad of noise (a mm at the tool through the arm's weakest direction).
        assert est.offsets == pytest.approx(-bias, abs=0.015)
        errs_hall.append(np.linalg.norm(KIN.fk(q_hall)[:3, 3] - KIN.fk(q_true)[:3, 3]))
        errs_vs.append(np.linalg.norm(est.ee_pose(q_hall)[:3, 3] - KIN.fk(q_true)[:3, 3]))
    assert np.mean(offsets, axis=0) == pytest.approx(-bias, abs=0.002)
    assert np.mean(errs_vs) < 0.0015          # about the marker's own noise
    assert np.mean(errs_hall) > 10 * np.mean(errs_vs)
    assert est.n_updates == 30


def test_between_detections_the_latest_offsets_correct_the_hall_readings():
    est = VisualServoJointEstimator(KIN, T_BASE_CAMERA, T_MARKER_EE)
    bias = np.array([0.02, 0.01, -0.03, 0.0])
    q_true = np.radians([0, 30, 45, 0])
    est.update(marker_view(KIN.fk(q_true) @ CFG.T_ee_marker()), q_true + bias, t_s=4.0)
    assert est.last_update_s == 4.0
    q_later = q_true + np.array([0.05, -0.04, 0.1, 0.2])      # the arm has moved; no new view yet
    assert est.joints(q_later + bias) == pytest.approx(q_later, abs=1e-9)


def test_an_outlier_detection_is_rejected_when_gating_is_on():
    est = VisualServoJointEstimator(KIN, T_BASE_CAMERA, T_MARKER_EE, max_jump_rad=0.1)
    q = np.radians([0, 30, 45, 0])
    assert est.update(marker_view(KIN.fk(q) @ CFG.T_ee_marker()), q)
    wrong = np.radians([-20, 30, 45, 0])                        # a view of some other pose
    assert not est.update(marker_view(KIN.fk(wrong) @ CFG.T_ee_marker()), q)
    assert est.offsets == pytest.approx(np.zeros(4), abs=1e-9)
    assert est.n_rejected == 1


def test_a_detection_out_of_the_arms_reach_is_rejected_and_the_offsets_kept():
    est = VisualServoJointEstimator(KIN, T_BASE_CAMERA, T_MARKER_EE)
    q = np.radians([0, 30, 45, 0])
    est.update(marker_view(KIN.fk(q) @ CFG.T_ee_marker()), q - 0.01)
    assert not est.update(marker_view(pose_to_T([2.0, 0.0, 0.0], [0.0, 0.0, 0.0])), q)
    assert est.offsets == pytest.approx(0.01 * np.ones(4), abs=1e-9)
    assert est.n_rejected == 1


def test_smoothing_blends_successive_offsets():
    est = VisualServoJointEstimator(KIN, T_BASE_CAMERA, T_MARKER_EE, smoothing=0.5)
    q = np.radians([0, 30, 45, 0])
    view = marker_view(KIN.fk(q) @ CFG.T_ee_marker())
    est.update(view, q)                                         # first: taken as is (zero offsets)
    est.update(view, q - 0.02)                                  # true offsets now +0.02: half-way there
    assert est.offsets == pytest.approx(0.01 * np.ones(4), abs=1e-9)


def _drive_true(arm: StubArm, q_target: np.ndarray, dt_s: float = 0.05) -> None:
    """Test helper: steer the stub arm's true joints to ``q_target`` (to within the minimum-speed step)."""
    for _ in range(2000):
        err = q_target - arm.q_true_rad
        if np.all(np.abs(err) < arm.cfg.min_speed_radps * dt_s):
            return
        vmin = arm.cfg.min_speed_radps
        cmd = np.where(np.abs(err) < vmin * dt_s, 0.0, np.sign(err) * np.clip(np.abs(err), vmin, 0.3))
        arm.set_joint_velocities(cmd)
        arm.step(dt_s)
    raise AssertionError("the arm did not get there")


def _initialise(arm: StubArm) -> None:
    for _ in range(2000):
        if all(arm.at_limits):
            break
        arm.set_joint_velocities(-0.25 * np.ones(4))
        arm.step(0.05)
    arm.set_zero()


def test_calibrated_estimator_corrects_the_stub_arms_transmission_error():
    """On the stub arm (true kinematics slightly off the nominal model, non-linear transmission), the
    marker-corrected tool position agrees with what the camera sees to within a few mm, where hall
    readings alone are off by centimetres near the edges of the workspace. Positions are compared in
    the camera frame, where the objects to manipulate are detected (eq. 15): an error in the calibrated
    ^bM_c then cancels."""
    rng = np.random.default_rng(5)
    arm = StubArm(CFG, rng)
    _initialise(arm)
    _drive_true(arm, np.array(CFG.calibration_q_rad))
    q_hall = arm.read_encoders().hall_counts_rad
    est = VisualServoJointEstimator.calibrated(KIN, marker_view(arm.T_base_jaw_marker(), rng), q_hall,
                                               T_MARKER_EE)
    T_camera_base_est = inv_T(est.T_base_camera)

    def camera_error(T_base_ee_estimate: np.ndarray) -> float:
        seen = (T_camera_base_est @ T_base_ee_estimate)[:3, 3]
        return float(np.linalg.norm(seen - (inv_T(T_BASE_CAMERA) @ arm.T_base_ee())[:3, 3]))

    _drive_true(arm, np.array([-1.45, 1.45, 1.9, 0.5]))            # near the edges of the workspace
    q_hall = arm.read_encoders().hall_counts_rad
    est.update(marker_view(arm.T_base_jaw_marker(), rng), q_hall)
    assert camera_error(KIN.fk(q_hall)) > 0.01
    assert camera_error(est.ee_pose(q_hall)) < 0.003
