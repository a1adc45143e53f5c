"""The stub's device imperfections: sensor biases, drift, bottom-lock losses and latency, thruster deadband,
reverse asymmetry and gain spread, the per-run plant, and that a seed still reproduces all of them."""

import math

import numpy as np
import pytest

from iauv.vehicles.params import load_vehicle_params
from iauv.vehicles.stub.config import (
    PlantSpread,
    ThrusterImperfections,
    load_sensors_config,
    load_stub_config,
)
from iauv.vehicles.stub.dynamics import RigidBodyState, ThrusterBank, perturbed_params
from iauv.vehicles.stub.scenario import Scenario, parse_scenario
from iauv.vehicles.stub.sensors import NavigationSensors
from iauv.vehicles.stub.world import StubWorld

CFG = load_sensors_config()
DT = 0.05
ETA = [1.0, -2.0, 3.0, 0.0, 0.0, 0.5]
NU = [0.3, -0.1, 0.05, 0.0, 0.0, 0.0]


def run_sensors(seconds, seed, cfg=CFG, nu_of_t=None):
    s = NavigationSensors(cfg, np.random.default_rng(seed), dt_s=DT)
    for k in range(1, int(round(seconds / DT)) + 1):
        nu = NU if nu_of_t is None else nu_of_t(k * DT)
        s.sample(k * DT, ETA, nu)
    return s


def test_dvl_offsets_and_scale_errors_differ_between_runs_with_the_configured_spread():
    biases = np.array([run_sensors(0.0, seed).dvl_bias_mps for seed in range(400)])
    scales = np.array([run_sensors(0.0, seed).dvl_scale for seed in range(400)])
    assert biases.std() == pytest.approx(CFG.dvl.bias_std_mps, rel=0.1)
    assert (scales - 1.0).std() == pytest.approx(CFG.dvl.scale_error_std, rel=0.1)


def test_dvl_readings_carry_the_runs_bias_and_scale():
    s = run_sensors(200.0, seed=3)
    v = np.array([r.velocity_mps for r in s.read_dvl()])
    expected = s.dvl_scale * np.array(NU[:3]) + s.dvl_bias_mps
    assert np.abs(v.mean(axis=0) - expected).max() < 4 * CFG.dvl.velocity_std_mps / math.sqrt(len(v))


def test_dvl_loses_bottom_lock_about_as_often_and_as_long_as_configured():
    seconds = 1800.0                 # 9,000 readings: within the sensor's buffer of unread readings
    s = run_sensors(seconds, seed=5)
    stamps = np.array([r.t_s for r in s.read_dvl()])
    gaps = np.diff(stamps)
    period = 1.0 / CFG.dvl.rate_hz
    losses = gaps[gaps > 1.5 * period]
    expected_losses = seconds * CFG.dvl.dropout_rate_hz
    assert len(losses) == pytest.approx(expected_losses, rel=0.4)      # about 30 +- 5.5 (Poisson)
    # A loss of k missed pings leaves a gap of (k + 1) periods; its mean is near the configured duration.
    assert (losses - period).mean() == pytest.approx(CFG.dvl.dropout_mean_s, rel=0.35)
    missing = 1.0 - len(stamps) / (seconds * CFG.dvl.rate_hz)
    assert 0.0 < missing < 0.1


def test_the_ahrs_heading_has_a_per_run_offset_and_drifts_as_a_random_walk():
    finals = []
    for seed in range(60):
        s = run_sensors(100.0, seed)
        yaw = np.array([r.rpy_rad[2] for r in s.read_ahrs()]) - ETA[5]
        finals.append(yaw[-40:].mean() - s.heading_bias_rad)
        assert yaw[:20].mean() == pytest.approx(s.heading_bias_rad, abs=0.006)
    # After 100 s the random walk has spread by rw sqrt(100 s).
    assert np.std(finals) == pytest.approx(CFG.ahrs.heading_random_walk_rad_per_sqrt_s * 10.0, rel=0.3)


def test_depth_carries_a_per_run_offset():
    offsets = [run_sensors(0.0, seed).depth_offset_m for seed in range(300)]
    assert np.std(offsets) == pytest.approx(CFG.depth.offset_std_m, rel=0.12)
    s = run_sensors(100.0, seed=2)
    depth = np.array([r.depth_m for r in s.read_depth()])
    assert depth.mean() == pytest.approx(ETA[2] + s.depth_offset_m, abs=0.003)


def test_a_dvl_reading_measures_the_velocity_its_latency_earlier():
    cfg = CFG.ideal().model_copy(update={"dvl": CFG.ideal().dvl.model_copy(
        update={"velocity_std_mps": 0.0, "latency_s": 0.2})})
    s = run_sensors(3.0, seed=0, cfg=cfg, nu_of_t=lambda t: [t, 0.0, 0.0, 0.0, 0.0, 0.0])
    readings = [r for r in s.read_dvl() if r.t_s > 0.25]     # once 0.2 s of history is kept
    assert len(readings) > 10
    for r in readings:
        assert r.velocity_mps[0] == pytest.approx(r.t_s - 0.2, abs=1e-9)


def test_ideal_sensors_have_no_bias_drift_dropout_or_latency():
    s = run_sensors(600.0, seed=1, cfg=CFG.ideal())
    assert np.all(s.dvl_bias_mps == 0.0) and np.all(s.dvl_scale == 1.0)
    assert s.heading_bias_rad == 0.0 and s.heading_drift_rad == 0.0 and s.depth_offset_m == 0.0
    assert len(s.read_dvl()) == 600 * CFG.dvl.rate_hz


def test_thrusters_have_a_deadband_and_weaker_reverse_thrust():
    params = load_vehicle_params()
    imp = ThrusterImperfections(deadband=0.05, reverse_ratio=0.8, gain_std=0.0)
    bank = ThrusterBank(params, imp)
    for _ in range(100):
        bank.step([0.04, 0.5, -0.5, 0.0, 0.0], DT)
    f = bank.thrust_n
    assert f[0] == 0.0
    assert f[1] == pytest.approx(140.0 * 0.25, rel=1e-6)
    assert f[2] == pytest.approx(-0.8 * 140.0 * 0.25, rel=1e-6)


def test_thruster_gains_spread_unit_to_unit_from_the_generator():
    params = load_vehicle_params()
    imp = ThrusterImperfections(gain_std=0.05)
    gains = np.array([ThrusterBank(params, imp, np.random.default_rng(s)).gains for s in range(200)])
    assert gains.std() == pytest.approx(0.05, rel=0.12)
    assert ThrusterBank(params, imp, np.random.default_rng(4)).gains == \
        ThrusterBank(params, imp, np.random.default_rng(4)).gains


def test_the_plant_is_drawn_around_the_nominal_parameters():
    nominal = load_vehicle_params()
    spread = PlantSpread(mass_std=0.02, added_mass_std=0.2, quadratic_damping_std=0.2)
    drawn = [perturbed_params(nominal, spread, np.random.default_rng(s)) for s in range(300)]
    masses = np.array([p.mass_kg for p in drawn])
    damping = np.array([p.quadratic_damping[0] for p in drawn])
    assert masses.mean() == pytest.approx(nominal.mass_kg, rel=0.01)
    assert masses.std() / nominal.mass_kg == pytest.approx(0.02, rel=0.15)
    assert damping.std() / nominal.quadratic_damping[0] == pytest.approx(0.2, rel=0.15)


def test_the_world_runs_a_drawn_plant_unless_imperfections_are_off():
    cfg = load_stub_config()
    start = RigidBodyState.at([0.0, 0.0, 2.0], 0.0)
    real = StubWorld(cfg, Scenario.default(), np.random.default_rng(8), start=start)
    ideal = StubWorld(cfg, parse_scenario("name: ideal\nimperfections: false\n"), np.random.default_rng(8),
                      start=start)
    assert real.params.mass_kg != cfg.params.mass_kg
    assert ideal.params is cfg.params and ideal.thrusters.gains == (1.0,) * 5
    # The same surge command takes the two plants to different speeds.
    for _ in range(60):              # 3 s: still in open water
        real.step([0.6, 0.6, 0.0, 0.0, 0.0])
        ideal.step([0.6, 0.6, 0.0, 0.0, 0.0])
    assert abs(real.state.nu[0] - ideal.state.nu[0]) > 1e-3


def test_a_seed_reproduces_the_imperfect_world_exactly():
    cfg = load_stub_config()

    def trajectory(seed):
        w = StubWorld(cfg, Scenario.default(), np.random.default_rng(seed))
        for _ in range(200):
            w.step([0.3, 0.2, -0.1, 0.1, 0.05])
        return w.state.eta.tolist(), [r.velocity_mps.tolist() for r in w.read_dvl()]

    assert trajectory(11) == trajectory(11)
    assert trajectory(11) != trajectory(12)
