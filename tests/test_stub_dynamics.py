"""The stub's rigid-body dynamics and thrusters: steady speeds, lag, saturation, failures, currents."""

import math

import numpy as np
import pytest

from iauv.vehicles.params import load_vehicle_params
from iauv.vehicles.stub.config import load_stub_config
from iauv.vehicles.stub.dynamics import (
    RigidBodyState,
    ThrusterBank,
    coefficients,
    dynamics_step,
    step_6dof,
    step_6dof_compiled,
    step_lists_6dof,
)
from iauv.vehicles.stub.scenario import load_scenario
from iauv.vehicles.stub.world import StubWorld

PARAMS = load_vehicle_params()
DT = load_stub_config().tank.physics.dt_s         # the stub's physics step (tank.yaml)
NO_CURRENT = np.zeros(3)


def run(state, tau, seconds, current=NO_CURRENT):
    for _ in range(int(round(seconds / DT))):
        state = dynamics_step(state, tau, current, PARAMS, DT)
    return state


def test_full_surge_thrust_reaches_the_expected_steady_speed():
    # Two surge thrusters at 140 N against 148 kg/m quadratic damping: sqrt(280 / 148) = 1.375 m/s.
    s = run(RigidBodyState.at([0.0, 0.0, 2.0]), [280.0, 0, 0, 0, 0, 0], 60.0)
    assert s.nu[0] == pytest.approx(math.sqrt(280.0 / 148.0), rel=1e-3)
    assert 1.3 < s.nu[0] < 1.45
    assert abs(s.nu[1]) < 1e-9 and abs(s.eta[1]) < 1e-9


def test_thrusters_at_full_setpoint_drive_the_vehicle_near_1_4_mps():
    bank = ThrusterBank(PARAMS)
    s = RigidBodyState.at([0.0, 0.0, 2.0])
    for _ in range(3000):
        s = dynamics_step(s, bank.step([1.0, 1.0, 0.0, 0.0, 0.0], DT), NO_CURRENT, PARAMS, DT)
    assert 1.3 < s.nu[0] < 1.45


def test_roll_and_pitch_stay_zero_under_any_wrench():
    rng = np.random.default_rng(5)
    s = RigidBodyState.at([0.0, 0.0, 2.0])
    for _ in range(500):
        s = dynamics_step(s, rng.uniform(-200, 200, 6), rng.uniform(-0.3, 0.3, 3), PARAMS, DT)
    assert s.eta[3] == 0.0 and s.eta[4] == 0.0
    assert s.nu[3] == 0.0 and s.nu[4] == 0.0


def test_yaw_moment_turns_the_vehicle_at_the_damped_steady_rate():
    # 20 N m against 130 r + 180 r|r|: r = (-130 + sqrt(130^2 + 4 * 180 * 20)) / (2 * 180).
    s = run(RigidBodyState.at([0.0, 0.0, 2.0]), [0, 0, 0, 0, 0, 20.0], 10.0)
    expected = (-130 + math.sqrt(130 ** 2 + 4 * 180 * 20)) / 360
    assert s.nu[5] == pytest.approx(expected, rel=1e-3)
    assert -math.pi <= s.eta[5] < math.pi


def test_heading_rotates_the_surge_into_the_world_frame():
    s = run(RigidBodyState.at([0.0, 0.0, 2.0], math.pi / 2), [100.0, 0, 0, 0, 0, 0], 10.0)
    assert s.eta[1] > 5.0            # heading east: moves east
    assert abs(s.eta[0]) < 1e-6


def test_a_constant_current_drifts_an_idle_vehicle_at_the_current_speed():
    current = np.array([0.1, -0.05, 0.0])
    s = run(RigidBodyState.at([0.0, 0.0, 2.0], 0.7), np.zeros(6), 400.0, current)
    # Ground velocity in NED approaches the current; the vehicle has drifted with it.
    c, sn = math.cos(s.eta[5]), math.sin(s.eta[5])
    v_ned = [c * s.nu[0] - sn * s.nu[1], sn * s.nu[0] + c * s.nu[1]]
    assert v_ned == pytest.approx([0.1, -0.05], abs=0.01)
    assert s.eta[0] > 20.0 and s.eta[1] < -10.0


def test_the_integration_stays_bounded_under_large_forces_at_the_stubs_step():
    s = run(RigidBodyState.at([0.0, 0.0, 2.0]), [600.0, -600.0, 600.0, 0, 0, 300.0], 60.0)
    assert np.all(np.isfinite(s.eta)) and np.all(np.isfinite(s.nu))
    assert np.all(np.abs(s.nu[:3]) < 3.0) and abs(s.nu[5]) < 2.0


def test_dynamics_step_does_not_modify_its_input_state():
    s = RigidBodyState.at([1.0, 2.0, 3.0], 0.1, nu=[0.2, 0.0, 0.0, 0.0, 0.0, 0.1])
    before = (s.eta.copy(), s.nu.copy())
    dynamics_step(s, [50.0, 0, 0, 0, 0, 0], NO_CURRENT, PARAMS, DT)
    assert np.array_equal(s.eta, before[0]) and np.array_equal(s.nu, before[1])


def test_thruster_setpoints_are_clipped_to_plus_minus_one():
    bank = ThrusterBank(PARAMS)
    for _ in range(200):
        tau = bank.step([5.0, -3.0, 2.0, -2.0, 10.0], DT)
    assert bank.thrust_n == pytest.approx([140.0, -140.0, 140.0, -140.0, 140.0])
    assert tau[0] == pytest.approx(0.0, abs=1e-9)      # the two surge thrusters cancel
    assert tau[1] == pytest.approx(140.0)


def test_thrust_follows_a_first_order_lag_and_the_square_law():
    bank = ThrusterBank(PARAMS)
    tc = PARAMS.thrusters[0].time_constant_s
    steps = int(round(tc / DT))
    for _ in range(steps):
        bank.step([0.5, 0.0, 0.0, 0.0, 0.0], DT)
    # After one time constant the setpoint is at 1 - e^-1 of 0.5; thrust = 140 u |u|.
    u = 0.5 * (1.0 - math.exp(-1.0))
    assert bank.thrust_n[0] == pytest.approx(140.0 * u * u, rel=1e-6)
    for _ in range(100):
        bank.step([0.5, 0.0, 0.0, 0.0, 0.0], DT)
    assert bank.thrust_n[0] == pytest.approx(35.0, rel=1e-4)


def test_the_wrench_follows_the_thruster_allocation_matrix():
    bank = ThrusterBank(PARAMS)
    for _ in range(300):
        tau = bank.step([0.2, -0.4, 0.6, 0.3, -0.5], DT)
    assert tau == pytest.approx(PARAMS.thruster_allocation_matrix() @ bank.thrust_n)
    assert tau[5] != 0.0             # unequal surge thrusters make a yaw moment


def test_a_failed_thruster_gives_no_thrust_until_restored():
    bank = ThrusterBank(PARAMS)
    bank.fail("surge_port")
    for _ in range(100):
        tau = bank.step([1.0, 1.0, 0.0, 0.0, 0.0], DT)
    assert bank.thrust_n[0] == 0.0 and bank.failed[0]
    assert tau[0] == pytest.approx(140.0, rel=1e-3)
    assert tau[5] < 0.0              # only the starboard thruster pushes: the bow turns to port
    bank.restore(0)
    for _ in range(100):
        tau = bank.step([1.0, 1.0, 0.0, 0.0, 0.0], DT)
    assert tau[0] == pytest.approx(280.0, rel=1e-3)


def test_unknown_thrusters_and_wrong_setpoint_counts_are_rejected():
    bank = ThrusterBank(PARAMS)
    with pytest.raises(ValueError, match="no thruster named"):
        bank.fail("bow_thruster")
    with pytest.raises(ValueError, match="out of range"):
        bank.fail(7)
    with pytest.raises(ValueError, match="expected 5"):
        bank.step([0.0, 0.0], DT)


def _free_flight(dt_s: float, seconds: float = 60.0, roll_pitch: bool = False) -> np.ndarray:
    """Pose (x, y, z, roll, pitch, yaw) every 0.1 s of the stub world under random thruster setpoints
    re-drawn every 0.1 s (as fast as the controller can change them), in the tank's current and jet."""
    cfg = load_stub_config().with_roll_pitch(roll_pitch)
    scenario = load_scenario("vehicles/stub/scenarios/tank_current.yaml")
    start = RigidBodyState(np.array([0.0, 0.0, 2.5, 0.0, 0.0, 0.3]), np.zeros(6))
    world = StubWorld(cfg, scenario, np.random.default_rng(3), start=start, dt_s=dt_s)
    setpoints = np.random.default_rng(11).uniform(-0.6, 0.6, (int(round(seconds / 0.1)), 5))
    steps = int(round(0.1 / dt_s))
    poses = []
    for sp in setpoints:
        for _ in range(steps):
            world.step(sp)
        poses.append(world.state.eta.tolist())
    return np.array(poses)


@pytest.mark.parametrize("roll_pitch", [False, True], ids=["4dof", "6dof"])
def test_the_physics_step_keeps_close_to_a_1_ms_reference_under_random_thrust_steps(roll_pitch):
    """The accuracy quoted in tank.yaml for its ``dt_s``: the drift from a 1 ms step stays within 3 cm and
    0.08 deg in yaw over 60 s with roll and pitch held (measured 2.1 cm and 0.05 deg at 0.05 s; the
    end-of-step thrust of an earlier scheme gave 5.1 cm and 0.16 deg), within 3.5 cm, 0.08 deg in yaw and
    0.1 deg in roll and pitch with them free (measured 3.1 cm, 0.06 deg, 0.02 / 0.06 deg while the pitch
    reached 3.1 deg)."""
    reference = _free_flight(0.001, roll_pitch=roll_pitch)
    poses = _free_flight(DT, roll_pitch=roll_pitch)
    assert np.abs(poses[:, :3] - reference[:, :3]).max() < (0.035 if roll_pitch else 0.03)
    assert math.degrees(np.abs(poses[:, 5] - reference[:, 5]).max()) < 0.08
    assert math.degrees(np.abs(poses[:, 3:5] - reference[:, 3:5]).max()) < 0.1
    if roll_pitch:
        assert math.degrees(np.abs(reference[:, 4]).max()) > 1.0      # the pitch did move
    else:
        assert not np.any(reference[:, 3:5])
    assert np.linalg.norm(np.diff(reference[:, :3], axis=0), axis=1).sum() > 5.0    # it did move


def test_the_compiled_6dof_step_is_the_python_step_bit_for_bit():
    """The world runs the 6-DoF step compiled by numba (``step_6dof_compiled``); the same source run as
    Python is the reference. Random states, wrenches and currents, headings near the +-pi wrap included."""
    c = coefficients(load_vehicle_params())
    rng = np.random.default_rng(3)
    for i in range(3000):
        eta = rng.normal(0.0, 0.5, 6).tolist()
        if i % 3 == 0:
            eta[5] = float(rng.choice([-1.0, 1.0]) * (math.pi - abs(rng.normal(0.0, 0.01))))
        nu, tau, cur = rng.normal(0.0, 0.3, 6).tolist(), rng.normal(0.0, 50.0, 6).tolist(), \
            rng.normal(0.0, 0.2, 3).tolist()
        eta1, nu1 = step_lists_6dof(eta, nu, tau, cur, c, 0.05)
        assert eta1 + nu1 == list(step_6dof(eta, nu, tau, cur, c.packed_6dof, 0.05))
    # Integers are converted, not compiled for again.
    assert step_lists_6dof([0, 0, 1, 0, 0, 0], [0] * 6, [1, 0, 0, 0, 0, 0], [0, 0, 0], c, 0.05) == \
        step_lists_6dof([0.0, 0.0, 1.0, 0, 0, 0], [0.0] * 6, [1.0, 0, 0, 0, 0, 0], [0.0] * 3, c, 0.05)
    assert len(step_6dof_compiled.signatures) == 1
