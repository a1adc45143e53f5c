"""Benchmarks of the arm's kinematics, visual servoing and resolved-rate control.

- ``arm_ik_solves_per_s``: :meth:`vehicles.arm_kinematics.ArmKinematics.ik` calls per second on random
  reachable positions.
- ``arm_control_cycles_per_s``: closed-loop cycles per second of what the executive and the stub do for
  the arm each control period: read the encoders, correct them with the visual-servo offsets (refreshed
  from a marker view every fourth cycle, eqs. 13-14), one resolved-rate update (eq. 16) and one stub step.
- ``arm_visual_servo_gain``: mean true tool-to-waypoint error with hall sensors alone divided by the same
  with visual servoing, over the valve and connector waypoints of a docked vehicle (the paper's reason
  for visual servoing; larger is better).
"""

from __future__ import annotations

import time

import numpy as np

from iauv.controllers.resolved_rate import ResolvedRateController
from iauv.estimators.visual_servo import VisualServoJointEstimator, calibrate_T_base_camera
from iauv.geometry import inv_T, pose_to_T, transform_points
from iauv.vehicles.arm_kinematics import ArmKinematics, load_arm_config
from iauv.vehicles.layout import T_body_arm_base, T_body_stereo, load_layout, load_panel
from iauv.vehicles.stub.arm import StubArm

DT_S = 0.05
MARKER_EVERY = 4


def _setup():
    cfg = load_arm_config()
    layout = load_layout()
    T_base_camera = inv_T(T_body_arm_base(layout)) @ T_body_stereo(layout, "left")
    return cfg, ArmKinematics(cfg), T_base_camera


def _marker_view(arm: StubArm, T_base_camera: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    T = inv_T(T_base_camera) @ arm.T_base_jaw_marker()
    return T @ pose_to_T(rng.normal(0.0, 0.0005, 3), rng.normal(0.0, 0.005, 3))


def arm_ik_solves_per_s() -> float:
    cfg, kin, _ = _setup()
    rng = np.random.default_rng(0)
    targets = [kin.fk(rng.uniform(cfg.lower_rad, cfg.upper_rad))[:3, 3] for _ in range(2000)]
    start = time.perf_counter()
    for p in targets:
        kin.ik(p)
    return len(targets) / (time.perf_counter() - start)


def _waypoints() -> list[np.ndarray]:
    layout, panel = load_layout(), load_panel()
    T_base_body = inv_T(T_body_arm_base(layout))
    body_in_p = np.array([layout.docked_x_m, 0.0, 0.0])
    back = np.array([0.08, 0.0, 0.0])
    out = []
    for obj in (panel.valve.position_m, panel.connector.position_m):
        for p in (np.asarray(obj) - back, np.asarray(obj), np.asarray(obj) - back):
            out.append(transform_points(T_base_body, p - body_in_p)[0])
    return out


def _mission(seed: int, visual_servo: bool) -> tuple[list[float], int, float]:
    """(true errors per waypoint, control cycles run, seconds spent in them)."""
    cfg, kin, T_base_camera = _setup()
    rng = np.random.default_rng(seed)
    arm = StubArm(cfg, rng)
    ctrl = ResolvedRateController(kin)
    arm.drive_to_limits_and_zero(DT_S)
    est = None
    cycles, elapsed = 0, 0.0

    def drive(target: np.ndarray) -> None:
        nonlocal cycles, elapsed
        for k in range(round(40.0 / DT_S)):
            start = time.perf_counter()
            q_hall = arm.read_encoders().hall_counts_rad
            if est is not None and k % MARKER_EVERY == 0:
                est.update(_marker_view(arm, T_base_camera, rng), q_hall)
            q = est.joints(q_hall) if est is not None else q_hall
            qdot = ctrl.update(q, target, DT_S)
            arm.set_joint_velocities(np.zeros(4) if ctrl.reached else qdot)
            arm.step(DT_S)
            elapsed += time.perf_counter() - start
            cycles += 1
            if ctrl.reached:
                return

    drive(kin.fk(cfg.calibration_q_rad)[:3, 3])
    T_base_camera_est = calibrate_T_base_camera(_marker_view(arm, T_base_camera, rng),
                                                arm.read_encoders().hall_counts_rad, kin, cfg.T_marker_ee())
    if visual_servo:
        est = VisualServoJointEstimator(kin, T_base_camera_est, cfg.T_marker_ee())
    to_est = T_base_camera_est @ inv_T(T_base_camera)
    errors = []
    for p in _waypoints():
        drive(transform_points(to_est, p)[0])
        errors.append(float(np.linalg.norm(arm.T_base_ee()[:3, 3] - p)))
    return errors, cycles, elapsed


def arm_control_cycles_per_s() -> float:
    _, cycles, elapsed = _mission(0, visual_servo=True)
    return cycles / elapsed


def arm_visual_servo_gain() -> float:
    vs = [e for seed in range(3) for e in _mission(seed, True)[0]]
    hall = [e for seed in range(3) for e in _mission(seed, False)[0]]
    return float(np.mean(hall) / np.mean(vs))


METRICS = {
    "arm_ik_solves_per_s": arm_ik_solves_per_s,
    "arm_control_cycles_per_s": arm_control_cycles_per_s,
    "arm_visual_servo_gain": arm_visual_servo_gain,
}
