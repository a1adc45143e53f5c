"""The stub's navigation sensors: rates, noise of the configured size, timestamps, GPS only at the
surface, and dropouts and depth spikes through the world's faults."""

import math

import numpy as np
import pytest

from iauv.vehicles.stub.config import load_sensors_config, load_stub_config
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import Fault, Scenario, parse_scenario
from iauv.vehicles.stub.sensors import NavigationSensors
from iauv.vehicles.stub.world import StubWorld

CFG = load_sensors_config().ideal()       # white noise only; the imperfections: test_stub_imperfections.py
DT = 0.02
ETA = [1.0, -2.0, 3.0, 0.0, 0.0, 3.1]
NU = [0.3, -0.1, 0.05, 0.0, 0.0, 0.02]


def sampled(seconds, eta=ETA, nu=NU, seed=0, cfg=CFG):
    sensors = NavigationSensors(cfg, np.random.default_rng(seed))
    for k in range(1, int(round(seconds / DT)) + 1):
        sensors.sample(k * DT, eta, nu)
    return sensors


def test_each_sensor_samples_at_its_configured_rate():
    s = sampled(100.0, eta=[1.0, -2.0, 0.2, 0.0, 0.0, 0.0])   # at the surface, so the GPS has fixes too
    assert len(s.read_dvl()) == pytest.approx(100 * CFG.dvl.rate_hz, abs=1)
    assert len(s.read_ahrs()) == pytest.approx(100 * CFG.ahrs.rate_hz, abs=1)
    assert len(s.read_depth()) == pytest.approx(100 * CFG.depth.rate_hz, abs=1)
    assert len(s.read_gps()) == pytest.approx(100 * CFG.gps.rate_hz, abs=1)


def test_reads_return_only_the_readings_since_the_last_read_with_increasing_stamps():
    s = sampled(2.0)
    first = s.read_ahrs()
    assert s.read_ahrs() == []
    stamps = [r.t_s for r in first]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert all(0.0 < t <= 2.0 + 1e-9 for t in stamps)
    # Consecutive AHRS readings are one 20 Hz period apart on average.
    assert np.mean(np.diff(stamps)) == pytest.approx(1.0 / CFG.ahrs.rate_hz, rel=0.05)


def test_noise_has_zero_mean_and_the_configured_standard_deviation():
    s = sampled(400.0)
    dvl = np.array([r.velocity_mps for r in s.read_dvl()]) - NU[:3]
    ahrs = s.read_ahrs()
    yaw_err = np.array([(r.rpy_rad[2] - ETA[5] + math.pi) % (2 * math.pi) - math.pi for r in ahrs])
    roll_err = np.array([r.rpy_rad[0] for r in ahrs])
    rate_err = np.array([r.angular_velocity_radps for r in ahrs]) - NU[3:]
    depth_err = np.array([r.depth_m for r in s.read_depth()]) - ETA[2]
    # 2000 DVL/depth samples and 8000 AHRS samples: the sample std is within about 5 % of the true one.
    assert dvl.std(axis=0) == pytest.approx([CFG.dvl.velocity_std_mps] * 3, rel=0.08)
    assert np.abs(dvl.mean(axis=0)).max() < 4 * CFG.dvl.velocity_std_mps / math.sqrt(len(dvl))
    assert yaw_err.std() == pytest.approx(CFG.ahrs.yaw_std_rad, rel=0.05)
    assert roll_err.std() == pytest.approx(CFG.ahrs.roll_pitch_std_rad, rel=0.05)
    assert rate_err.std(axis=0) == pytest.approx([CFG.ahrs.angular_velocity_std_radps] * 3, rel=0.05)
    assert depth_err.std() == pytest.approx(CFG.depth.std_m, rel=0.08)
    assert abs(depth_err.mean()) < 4 * CFG.depth.std_m / math.sqrt(len(depth_err))


def test_readings_carry_their_configured_standard_deviation():
    s = sampled(1.0, eta=[0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
    assert s.read_dvl()[0].std_mps == CFG.dvl.velocity_std_mps
    assert s.read_ahrs()[0].std_rad == CFG.ahrs.yaw_std_rad
    assert s.read_depth()[0].std_m == CFG.depth.std_m
    assert s.read_gps()[0].std_m == CFG.gps.std_m


def test_each_reading_is_the_truth_plus_its_std_times_its_own_streams_normals():
    # Each sensor draws its noise from its own spawned stream, one block per reading, in order.
    eta = [1.0, -2.0, 0.2, 0.01, -0.02, 1.0]          # at the surface, so the GPS has fixes too
    s = sampled(3.0, eta=eta, seed=7)
    streams = dict(zip(("dvl", "ahrs", "depth", "gps"), np.random.default_rng(7).spawn(4), strict=True))
    dvl, ahrs, depth, gps = s.read_dvl(), s.read_ahrs(), s.read_depth(), s.read_gps()
    assert dvl and ahrs and depth and gps
    for r in dvl:
        n = streams["dvl"].standard_normal(3)
        np.testing.assert_array_equal(r.velocity_mps, np.array(NU[:3]) + n * CFG.dvl.velocity_std_mps)
    for r in ahrs:
        n = streams["ahrs"].standard_normal(6)
        a = CFG.ahrs
        yaw = (eta[5] + n[2] * a.yaw_std_rad + math.pi) % (2 * math.pi) - math.pi
        np.testing.assert_array_equal(r.rpy_rad, [eta[3] + n[0] * a.roll_pitch_std_rad,
                                                  eta[4] + n[1] * a.roll_pitch_std_rad, yaw])
        np.testing.assert_array_equal(r.angular_velocity_radps,
                                      np.array(NU[3:]) + n[3:] * a.angular_velocity_std_radps)
    for r in depth:
        assert r.depth_m == eta[2] + float(streams["depth"].standard_normal()) * CFG.depth.std_m
    for r in gps:
        n = streams["gps"].standard_normal(2)
        np.testing.assert_array_equal(r.north_east_m, np.array(eta[:2]) + n * CFG.gps.std_m)


def test_the_yaw_reading_wraps_to_plus_minus_pi():
    s = sampled(50.0, eta=[0.0, 0.0, 2.0, 0.0, 0.0, math.pi - 1e-3])
    yaws = np.array([r.rpy_rad[2] for r in s.read_ahrs()])
    assert np.all((yaws >= -math.pi) & (yaws < math.pi))
    assert np.any(yaws < 0.0)           # noise pushes some readings over +pi, which wrap to about -pi


def test_gps_is_absent_below_the_surface_and_present_at_it():
    deep = sampled(20.0, eta=[5.0, 1.0, CFG.gps.max_depth_m + 0.3, 0.0, 0.0, 0.0])
    assert deep.read_gps() == []
    shallow = sampled(20.0, eta=[5.0, 1.0, 0.1, 0.0, 0.0, 0.0])
    fixes = shallow.read_gps()
    assert len(fixes) == 20
    ne = np.array([f.north_east_m for f in fixes])
    assert np.abs(ne.mean(axis=0) - [5.0, 1.0]).max() < 4 * CFG.gps.std_m / math.sqrt(20)


def test_the_same_seed_gives_the_same_noise_and_another_seed_different_noise():
    a = [r.velocity_mps for r in sampled(5.0, seed=4).read_dvl()]
    b = [r.velocity_mps for r in sampled(5.0, seed=4).read_dvl()]
    c = [r.velocity_mps for r in sampled(5.0, seed=5).read_dvl()]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_scenario_sensor_overrides_change_rate_and_noise():
    scenario = parse_scenario("name: noisy\nimperfections: false\n"
                              "sensors: {dvl: {rate_hz: 10.0, velocity_std_mps: 0.05}}\n")
    world = StubWorld(load_stub_config(), scenario, np.random.default_rng(0),
                      start=RigidBodyState.at([0.0, 0.0, 2.0]))
    for _ in range(int(200.0 / world.dt_s)):
        world.step(np.zeros(5))
    dvl = world.read_dvl()
    assert len(dvl) == pytest.approx(2000, abs=1)
    assert np.array([r.velocity_mps for r in dvl]).std() == pytest.approx(0.05, rel=0.05)
    assert dvl[0].std_mps == 0.05


def world_with(faults_yaml=""):
    scenario = parse_scenario("name: faults\n" + faults_yaml, "faults.yaml")
    return StubWorld(load_stub_config(), scenario, np.random.default_rng(0),
                     start=RigidBodyState.at([0.0, 0.0, 2.0]))


def run(world, seconds):
    for _ in range(int(round(seconds / world.dt_s))):
        world.step(np.zeros(5))


def test_a_sensor_dropout_silences_that_sensor_for_its_duration_only():
    world = world_with("faults:\n"
                       "  - {kind: sensor_dropout, at_s: 2.0, duration_s: 3.0, params: {sensor: dvl}}\n")
    run(world, 10.0)
    stamps = [r.t_s for r in world.read_dvl()]
    assert not any(2.0 <= t < 5.0 for t in stamps)
    assert any(t < 2.0 for t in stamps) and any(t >= 5.0 for t in stamps)
    assert len(world.read_ahrs()) == pytest.approx(10 * CFG.ahrs.rate_hz, abs=1)   # the others carry on


def test_a_depth_spike_offsets_the_depth_readings_while_active():
    world = world_with()
    spike = Fault.make("depth_spike", {"offset_m": 1.5})
    run(world, 2.0)
    world.read_depth()
    world.inject(spike)
    run(world, 2.0)
    during = [r.depth_m for r in world.read_depth()]
    world.clear(spike)
    run(world, 2.0)
    after = [r.depth_m for r in world.read_depth()]
    assert np.mean(during) == pytest.approx(3.5, abs=0.03)
    assert np.mean(after) == pytest.approx(2.0, abs=0.03)


def test_default_scenario_world_samples_without_readings_before_the_first_period():
    world = StubWorld(load_stub_config(), Scenario.default(), np.random.default_rng(0))
    assert world.read_dvl() == [] and world.read_ahrs() == []
    world.step(np.zeros(5))
    assert world.read_dvl() == []
