"""The simulated ECA arm: speed shaping, limits, relative encoders, piston transmission, jaw, truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iauv.vehicles.arm_kinematics import ArmKinematics, load_arm_config
from iauv.vehicles.stub.arm import PistonTransmission, StubArm, shape_joint_speeds

CFG = load_arm_config()
NOMINAL = ArmKinematics(CFG)
DT = 0.05


def make_arm(seed: int = 0, **kwargs) -> StubArm:
    return StubArm(CFG, np.random.default_rng(seed), **kwargs)


def run(arm: StubArm, qdot, duration_s: float) -> None:
    for _ in range(round(duration_s / DT)):
        arm.set_joint_velocities(qdot)
        arm.step(DT)


def initialise(arm: StubArm) -> None:
    """Paper sec. VI: move every joint to its mechanical limit (all initialise at the lower one here),
    then fix the encoders' zero."""
    assert all(j.init_limit == "lower" for j in CFG.joints)
    arm.drive_to_limits_and_zero(DT)
    assert all(arm.at_limits)


def test_speed_shaping_follows_the_drivers_deadband_minimum_and_maximum():
    v = shape_joint_speeds([0.005, 0.03, -0.2, 0.1], CFG)
    assert v.tolist() == [0.0, 0.06, -0.2, 0.2]        # dead-band, raised to min, as is, jaw min 0.2
    v = shape_joint_speeds([1.0, -1.0, 0.3, 5.0], CFG)
    assert v.tolist() == [0.3, -0.3, 0.3, 0.6]         # clipped to the maxima


def test_a_command_below_the_minimum_speed_moves_the_joint_at_the_minimum():
    arm = make_arm()
    q0 = arm.q_true_rad
    run(arm, [0.0, 0.02, 0.0, 0.0], 1.0)
    assert arm.q_true_rad - q0 == pytest.approx([0.0, 0.06, 0.0, 0.0], abs=1e-9)


def test_a_command_inside_the_deadband_does_not_move_the_arm():
    arm = make_arm()
    q0 = arm.q_true_rad
    run(arm, [0.009, -0.009, 0.005, 0.02], 2.0)
    assert arm.q_true_rad == pytest.approx(q0, abs=1e-12)


def test_a_joint_stops_at_its_mechanical_limit_and_reports_it():
    arm = make_arm()
    run(arm, [0.3, 0.0, 0.0, 0.0], 10.0)
    assert arm.q_true_rad[0] == pytest.approx(CFG.joints[0].upper_rad)
    assert arm.at_limits == (True, False, False, False)
    run(arm, [-0.3, 0.0, 0.0, 0.0], 1.0)
    assert arm.at_limits[0] is False


def test_the_arm_stops_when_the_command_is_not_renewed():
    arm = make_arm()
    arm.set_joint_velocities([0.0, 0.1, 0.0, 0.0])
    for _ in range(40):   # 2 s without a new command; the timeout is 0.3 s
        arm.step(DT)
    moved = arm.q_true_rad[1] - CFG.stowed_q_rad[1]
    assert 0.1 * CFG.command_timeout_s <= moved <= 0.1 * (CFG.command_timeout_s + DT) + 1e-12


def test_the_encoder_zero_is_unknown_until_initialised_at_the_limits():
    a, b = make_arm(1), make_arm(2)
    assert not a.initialised
    ra, rb = a.read_encoders().hall_counts_rad, b.read_encoders().hall_counts_rad
    # Same true pose, different unknown zeros: the readings say nothing absolute.
    assert a.q_true_rad == pytest.approx(b.q_true_rad)
    assert np.max(np.abs(ra - rb)) > 0.05
    assert np.max(np.abs(ra - a.q_true_rad)) > 0.05
    for arm in (a, b):
        initialise(arm)
        assert arm.initialised
        r = arm.read_encoders()
        assert arm.at_limits == (True, True, True, True)
        # At the limits the reading is the driver's linear law there: within the transmission error
        # (under 2.5 deg) of the true limit, the same for any power-up zero.
        assert r.hall_counts_rad == pytest.approx(CFG.lower_rad, abs=math.radians(2.5))
    assert a.read_encoders().hall_counts_rad == pytest.approx(b.read_encoders().hall_counts_rad, abs=2e-3)


def test_set_zero_away_from_a_limit_leaves_that_joints_reading_off_by_the_distance_to_it():
    arm = make_arm()
    run(arm, [-0.3, -0.3, -0.3, 0.0], 10.0)      # jaw rotation still in the middle
    arm.set_zero()                                # the drivers cannot tell: they zero at the limits
    error = arm.read_encoders().hall_counts_rad - arm.q_true_rad
    assert np.all(np.abs(error[:3]) < math.radians(2.5))               # joints 1-3 were at their limits
    jaw = CFG.joints[3]
    limit = jaw.lower_rad if jaw.init_limit == "lower" else jaw.upper_rad
    assert error[3] == pytest.approx(limit - arm.q_true_rad[3], abs=0.003)
    assert abs(error[3]) > 0.3


def test_after_initialisation_readings_track_the_motion():
    arm = make_arm(4)
    initialise(arm)
    r0 = arm.read_encoders().hall_counts_rad
    run(arm, [0.1, 0.1, 0.1, 0.3], 3.0)
    r1 = arm.read_encoders().hall_counts_rad
    moved = arm.q_true_rad - CFG.lower_rad
    assert r1 - r0 == pytest.approx(moved, abs=math.radians(3.0))
    assert r1[3] - r0[3] == pytest.approx(moved[3], abs=0.003)   # direct drive: no transmission error


def test_piston_length_follows_the_law_of_cosines():
    j = CFG.joints[1]
    p = j.piston
    q = 0.3
    psi = p.psi_at_mid_rad + p.direction * p.swing_ratio * (q - j.mid_rad)
    expected = math.sqrt(p.pivot_a_m**2 + p.pivot_b_m**2 - 2 * p.pivot_a_m * p.pivot_b_m * math.cos(psi))
    lengths = PistonTransmission(CFG).piston_length_m([0.0, q, 0.0, 0.0])
    assert lengths[1] == pytest.approx(expected)
    assert math.isnan(lengths[3])   # the jaw rotation has no piston


def _tool_error_m(tr: PistonTransmission, q: np.ndarray) -> float:
    return float(np.linalg.norm(NOMINAL.fk(q)[:3, 3] - NOMINAL.fk(q + tr.error_rad(q))[:3, 3]))


def test_the_transmission_error_grows_towards_the_edges_of_the_workspace():
    tr = PistonTransmission(CFG)
    mid = 0.5 * (CFG.lower_rad + CFG.upper_rad)
    half = 0.5 * (CFG.upper_rad - CFG.lower_rad)
    rng = np.random.default_rng(0)

    def sample(fraction: float) -> list[float]:
        out = []
        for _ in range(100):
            q = mid + rng.choice([-1.0, 1.0], 4) * fraction * half
            out.append(_tool_error_m(tr, q))
        return out

    middle, halfway, edges = sample(0.2), sample(0.5), sample(0.95)
    assert tr.error_rad(mid) == pytest.approx(np.zeros(4), abs=1e-12)
    assert max(middle) < 0.001                       # sub-millimetre near the middle
    assert max(halfway) < 0.006                      # a few mm half-way out
    assert 0.01 <= np.mean(edges) <= 0.03            # 1-3 cm near the edges (paper sec. VI)
    assert np.mean(edges) > 5 * np.mean(halfway) > 5 * np.mean(middle)
    # Per joint, the angle error is monotonic in the distance from the middle of the range.
    for i in range(3):
        errs = [abs(tr.error_rad(mid + np.eye(4)[i] * f * half)[i]) for f in (0.1, 0.4, 0.7, 1.0)]
        assert errs == sorted(errs)


def test_the_jaw_takes_its_actuation_time_to_close():
    arm = make_arm()
    assert arm.jaw_open and not arm.jaw_closed
    arm.set_jaw(True)
    for _ in range(round(0.5 * CFG.jaw.actuation_time_s / DT)):
        arm.step(DT)
    assert not arm.jaw_closed and 0.4 < arm.jaw_fraction_closed < 0.6
    for _ in range(round(0.6 * CFG.jaw.actuation_time_s / DT)):
        arm.step(DT)
    assert arm.jaw_closed


def test_the_jaw_marker_is_the_tool_pose_times_its_mounting():
    arm = make_arm()
    run(arm, [0.1, 0.1, -0.1, 0.4], 2.0)
    assert arm.T_base_jaw_marker() == pytest.approx(arm.T_base_ee() @ CFG.T_ee_marker())
    assert CFG.T_marker_ee() @ CFG.T_ee_marker() == pytest.approx(np.eye(4))


def test_the_true_arm_differs_slightly_from_the_nominal_model():
    exact, perturbed = make_arm(5, model_errors=False), make_arm(5)
    q = exact.q_true_rad
    assert exact.T_base_ee() == pytest.approx(NOMINAL.fk(q))
    gap = np.linalg.norm(perturbed.T_base_ee()[:3, 3] - NOMINAL.fk(q)[:3, 3])
    assert 1e-4 < gap < 0.01


def test_link_capsules_run_from_the_base_to_the_tool_point():
    arm = make_arm()
    segments = arm.segments_base()
    assert len(segments) == 4
    assert segments[0][0] == pytest.approx(np.zeros(3))
    assert segments[-1][1] == pytest.approx(arm.T_base_ee()[:3, 3])
    for (_, p1, _), (p0, _, _) in zip(segments[:-1], segments[1:], strict=True):
        assert p1 == pytest.approx(p0)
    assert all(r > 0 for _, _, r in segments)


def test_the_same_seed_reproduces_the_readings():
    def trace(seed: int) -> list[float]:
        arm = make_arm(seed)
        out = []
        for _ in range(20):
            arm.set_joint_velocities([0.1, -0.1, 0.1, 0.2])
            arm.step(DT)
            out.extend(arm.read_encoders().hall_counts_rad.tolist())
        return out

    assert trace(7) == trace(7)
    assert trace(7) != trace(8)
