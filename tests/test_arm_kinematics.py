"""ECA arm kinematics: DH forward kinematics, Jacobians, inverse kinematics, workspace of a docked vehicle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iauv.errors import ConfigError
from iauv.geometry import inv_T, transform_points
from iauv.vehicles.arm_kinematics import ArmKinematics, UnreachableError, load_arm_config
from iauv.vehicles.layout import CONFIG_DIR, T_body_arm_base, load_layout, load_panel

CFG = load_arm_config()
KIN = ArmKinematics(CFG)
LO, HI = CFG.lower_rad, CFG.upper_rad


def planar_tool_position(q: np.ndarray) -> np.ndarray:
    """Tool position worked out by hand for the ECA's structure (alpha = pi/2, 0, pi/2, 0; d = 0, 0, 0, d4).

    Joint 1 turns the arm's plane about z0; in the plane (u along x1, v along z0) the shoulder, the elbow
    offset a3 and the forearm d4 add up as plane vectors, the forearm at 90 deg below x3.
    """
    j = CFG.joints
    th = [qi + ji.theta_offset_rad for qi, ji in zip(q, j, strict=True)]
    s23 = th[1] + th[2]
    d4 = j[3].d_m + CFG.tool.offset_along_axis_m
    u = j[0].a_m + j[1].a_m * math.cos(th[1]) + j[2].a_m * math.cos(s23) + d4 * math.sin(s23)
    v = j[1].a_m * math.sin(th[1]) + j[2].a_m * math.sin(s23) - d4 * math.cos(s23)
    return np.array([u * math.cos(th[0]), u * math.sin(th[0]), v])


def test_dh_table_matches_the_reference_parameters():
    a = [j.a_m for j in CFG.joints]
    offsets_deg = [math.degrees(j.theta_offset_rad) for j in CFG.joints]
    assert a == [0.08052, 0.44278, -0.083, 0.0]
    assert CFG.joints[3].d_m == 0.49938
    assert offsets_deg == pytest.approx([0.0, 7.98, 113.0, 0.0], abs=1e-6)
    assert np.degrees(LO) == pytest.approx([-90, 0, 0, -180])
    assert np.degrees(HI) == pytest.approx([30, 90, 120, 180])
    assert CFG.min_speed_radps.tolist() == [0.06, 0.06, 0.06, 0.2]


def test_fk_at_zero_matches_the_hand_computed_pose():
    T = KIN.fk(np.zeros(4))
    # theta2 + theta3 = 7.98 + 113 deg: forearm axis at (sin, 0, -cos) of that angle in the base frame.
    s23 = math.radians(120.98)
    assert T[:3, 2] == pytest.approx([math.sin(s23), 0.0, -math.cos(s23)], abs=1e-9)
    assert T[:3, 3] == pytest.approx([0.98985, 0.0, 0.24734], abs=1e-4)


@pytest.mark.parametrize("q_deg", [[0, 0, 0, 0], [-90, 45, 60, 30], [20, 80, 10, -120], [-45, 10, 110, 179]])
def test_fk_matches_the_planar_hand_derivation(q_deg):
    q = np.radians(q_deg)
    T = KIN.fk(q)
    assert T[:3, 3] == pytest.approx(planar_tool_position(q), abs=1e-12)
    assert T[:3, :3] @ T[:3, :3].T == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_fk_all_lists_every_link_frame_and_ends_at_the_tool():
    q = np.radians([-30, 40, 60, 10])
    frames = KIN.fk_all(q)
    assert len(frames) == 6
    assert frames[0] == pytest.approx(np.eye(4))
    assert frames[-1] == pytest.approx(KIN.fk(q))
    # The upper arm is a2 long and the forearm (frame 3 to the tool) is hypot(a3, d4).
    assert np.linalg.norm(frames[2][:3, 3] - frames[1][:3, 3]) == pytest.approx(0.44278)
    assert np.linalg.norm(frames[5][:3, 3] - frames[2][:3, 3]) == pytest.approx(math.hypot(0.083, 0.49938))


def test_jaw_rotation_turns_about_the_forearm_axis_without_moving_the_tool_point():
    q = np.radians([-20, 30, 50, 0])
    T0, T1 = KIN.fk(q), KIN.fk(q + [0, 0, 0, 1.0])
    assert T1[:3, 3] == pytest.approx(T0[:3, 3], abs=1e-12)
    assert T1[:3, 2] == pytest.approx(T0[:3, 2], abs=1e-12)
    assert float(T1[:3, 0] @ T0[:3, 0]) == pytest.approx(math.cos(1.0))


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return angle / (2.0 * math.sin(angle)) * axis


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_matches_finite_differences_of_the_forward_kinematics(seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(LO, HI)
    J = KIN.jacobian(q)
    h = 1e-6
    T0 = KIN.fk(q)
    for i in range(4):
        dq = np.zeros(4)
        dq[i] = h
        Tp, Tm = KIN.fk(q + dq), KIN.fk(q - dq)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        w = _rotation_vector(Tp[:3, :3] @ T0[:3, :3].T) / h
        assert J[:3, i] == pytest.approx(v, abs=1e-7)
        assert J[3:, i] == pytest.approx(w, abs=1e-5)
    assert KIN.position_jacobian(q) == pytest.approx(J[:3])
    assert KIN.position_jacobian(q)[:, 3] == pytest.approx(np.zeros(3), abs=1e-12)


in_limits = st.tuples(*[st.floats(float(lo), float(hi), allow_nan=False)
                        for lo, hi in zip(LO, HI, strict=True)])


@settings(max_examples=150, deadline=None, derandomize=True)
@given(in_limits)
def test_ik_round_trips_in_limit_configurations(q_tuple):
    q = np.array(q_tuple)
    p = KIN.fk(q)[:3, 3]
    q_ik = KIN.ik(p, q_seed=q)
    assert KIN.within_limits(q_ik)
    assert KIN.fk(q_ik)[:3, 3] == pytest.approx(p, abs=1e-9)
    assert q_ik[3] == q[3]                      # joint 4 kept from the seed
    # The seed itself is a solution, so the nearest one is the seed (the stretched and folded elbow
    # singularities lie outside the elbow's limits).
    assert q_ik[:3] == pytest.approx(q[:3], abs=1e-6)


def test_ik_from_another_seed_still_reaches_the_position():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(LO, HI)
        p = KIN.fk(q)[:3, 3]
        q_ik = KIN.ik(p, q_seed=rng.uniform(LO, HI))
        assert KIN.within_limits(q_ik)
        assert KIN.fk(q_ik)[:3, 3] == pytest.approx(p, abs=1e-9)


def test_ik_sets_a_requested_jaw_angle():
    p = KIN.fk(np.radians([-10, 40, 50, 0]))[:3, 3]
    q = KIN.ik(p, jaw_angle_rad=1.2)
    assert q[3] == 1.2
    assert KIN.fk(q)[:3, 3] == pytest.approx(p, abs=1e-9)


def test_ik_raises_a_clear_error_beyond_reach():
    with pytest.raises(UnreachableError, match="beyond the arm's reach"):
        KIN.ik([1.5, 0.0, 0.5])


@pytest.mark.parametrize("q_out", [[0, -0.5, 1.0, 0], [0.9, 0.5, 1.0, 0], [0, 0.3, -0.4, 0]])
def test_ik_raises_when_every_solution_breaks_a_joint_limit(q_out):
    p = KIN.fk(q_out)[:3, 3]
    with pytest.raises(UnreachableError, match="joint limit"):
        KIN.ik(p)
    # Estimation from a measurement may land beyond a limit: then the limits are not enforced.
    q = KIN.ik(p, q_seed=q_out, respect_limits=False)
    assert q == pytest.approx(np.array(q_out, dtype=float), abs=1e-9)


def test_ik_pose_recovers_the_jaw_rotation_from_the_orientation():
    q = np.radians([-35, 25, 70, -140])
    assert KIN.ik_pose(KIN.fk(q), q_seed=q + 0.05) == pytest.approx(q, abs=1e-9)


def test_within_limits_checks_every_joint():
    assert KIN.within_limits(CFG.stowed_q_rad)
    assert not KIN.within_limits([0.6, 0.5, 0.5, 0.0])     # slew beyond +30 deg
    assert not KIN.within_limits([0.0, 0.5, 0.5, 3.3])     # jaw rotation beyond 180 deg


def _docked_targets_base() -> dict[str, np.ndarray]:
    """Valve and connector and their pre-manipulation waypoints (8 cm back along P x) in the arm base,
    with the vehicle docked (body at docked_x_m on the panel axis, axes parallel to P)."""
    layout, panel = load_layout(), load_panel()
    T_base_body = inv_T(T_body_arm_base(layout))
    body_in_p = np.array([layout.docked_x_m, 0.0, 0.0])
    out = {}
    for name, p_panel in (("valve", panel.valve.position_m), ("connector", panel.connector.position_m)):
        p_body = np.asarray(p_panel) - body_in_p
        out[name] = transform_points(T_base_body, p_body)[0]
        out[name + "_pre"] = transform_points(T_base_body, p_body - [0.08, 0.0, 0.0])[0]
    return out


def test_valve_connector_and_pre_manipulation_waypoints_are_in_the_workspace_when_docked():
    targets = _docked_targets_base()
    assert targets["valve"] == pytest.approx([0.47, 0.12, 0.78], abs=0.01)
    z_body_x_in_base = inv_T(T_body_arm_base(load_layout()))[:3, :3] @ [1.0, 0.0, 0.0]
    for name, p in targets.items():
        q = KIN.ik(p)
        assert KIN.within_limits(q)
        assert KIN.fk(q)[:3, 3] == pytest.approx(p, abs=1e-9)
        # The forearm lines up with the objects' axis (body x): within 3 deg at the objects, 10 deg 8 cm back.
        cos_angle = float(KIN.fk(q)[:3, 2] @ z_body_x_in_base)
        assert cos_angle > math.cos(math.radians(10.0 if name.endswith("_pre") else 3.0)), name


def test_a_malformed_arm_file_raises_a_located_config_error(tmp_path):
    path = tmp_path / "arm.yaml"
    src = (CONFIG_DIR / "arm.yaml").read_text()
    path.write_text(src.replace("upper_rad: 0.5235987755982988", "upper_rad: -2.0", 1))
    with pytest.raises(ConfigError) as info:
        load_arm_config(path)
    assert "lower_rad must be below upper_rad" in str(info.value)
    assert str(info.value).startswith(f"{path}:")
