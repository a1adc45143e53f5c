"""The tank thruster's jet: a turbulent round jet that carries the thruster's momentum, spreads at the
documented rate, decays as 1/s on its axis, and carries turbulence of the configured intensity."""

import math

import numpy as np
import pytest

from iauv.vehicles.stub.config import load_tank_config
from iauv.vehicles.stub.current import WATER_DENSITY_KG_M3, TankThruster, jet_velocity_ned

CFG = load_tank_config().thruster.model_copy(update={"enabled": True})
ORIGIN = [0.0, 0.0, 2.0]
THRUST_N = 70.0


def axial_speed(s, rho=0.0):
    return jet_velocity_ned(CFG, ORIGIN, 0.0, THRUST_N, [s, rho, ORIGIN[2]])[0]


def test_the_jets_momentum_flux_is_the_thrust_at_every_distance():
    for s in (1.0, 3.0, 6.0):
        r = np.linspace(0.0, 3.0, 3001)
        u = np.array([axial_speed(s, rho) for rho in r])
        flux_n = WATER_DENSITY_KG_M3 * np.trapezoid(u ** 2 * 2.0 * math.pi * r, r)
        assert flux_n == pytest.approx(THRUST_N, rel=0.01)


def test_the_centreline_velocity_decays_as_one_over_distance_from_the_virtual_origin():
    s0 = CFG.nozzle_radius_m / CFG.spreading_rate
    assert axial_speed(2.0) * (2.0 + s0) == pytest.approx(axial_speed(6.0) * (6.0 + s0), rel=1e-9)


def test_the_half_velocity_radius_grows_at_the_spreading_rate():
    s0 = CFG.nozzle_radius_m / CFG.spreading_rate
    for s in (2.0, 5.0):
        r_half = CFG.spreading_rate * (s + s0)
        assert axial_speed(s, r_half) == pytest.approx(0.5 * axial_speed(s), rel=1e-9)


def test_no_jet_behind_the_thruster_or_beyond_the_far_wall():
    assert axial_speed(-0.5) == 0.0
    assert axial_speed(CFG.max_range_m + 0.1) == 0.0


def test_the_turbulence_has_the_configured_intensity_and_comes_from_the_runs_generator():
    T = np.eye(4)
    jet = TankThruster(CFG, T, np.random.default_rng(3))
    eta = [-1.6 + 0.0, -3.2 + 3.0, 0.0, 0.0, 0.0, math.pi / 2]   # 3 m down the jet, on its axis, along it
    jet.setpoint = jet.target_setpoint = 0.5
    jet._next_draw_s = math.inf
    mean = np.array(jet.mean_velocity_ned(eta))
    samples = np.array([jet.water_velocity_ned(eta, 0.05) for _ in range(40000)])
    axis = np.array([math.cos(jet.yaw_rad), math.sin(jet.yaw_rad), 0.0])
    across = np.array([-axis[1], axis[0], 0.0])
    along = samples @ axis
    lateral = samples @ across
    # The hull average over bow and stern (along the jet, where it barely changes) is close to the point mean.
    u = float(mean @ axis)
    assert along.mean() == pytest.approx(u, rel=0.05)
    assert along.std() / u == pytest.approx(CFG.turbulence_intensity[0], rel=0.15)
    assert lateral.std() / u == pytest.approx(CFG.turbulence_intensity[1], rel=0.15)
    again = TankThruster(CFG, T, np.random.default_rng(3))
    again.setpoint = again.target_setpoint = 0.5
    assert np.array_equal(np.array([again.water_velocity_ned(eta, 0.05) for _ in range(100)]), samples[:100])


def test_the_jets_setpoint_draws_are_those_of_the_jet_stream_whatever_the_turbulence():
    a = TankThruster(CFG, np.eye(4), np.random.default_rng(9))
    b = TankThruster(CFG.model_copy(update={"turbulence_intensity": [0.0, 0.0]}), np.eye(4),
                     np.random.default_rng(9))
    for k in range(2000):
        a.update(k * 0.05, 0.05)
        b.update(k * 0.05, 0.05)
        a.water_velocity_ned([-1.6, 0.0, 0.0, 0.0, 0.0, 0.0], 0.05)
    assert a.target_setpoint == b.target_setpoint
