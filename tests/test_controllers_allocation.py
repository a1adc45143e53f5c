"""Thruster allocation (controllers/allocation.py): a feasible wrench is reproduced exactly, an
infeasible one is scaled down keeping its direction, and the quadratic thruster model is inverted."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iauv.controllers.allocation import ThrusterAllocator, setpoint_to_thrust, thrust_to_setpoint
from iauv.vehicles.params import load_vehicle_params


@pytest.fixture(scope="module")
def alloc() -> ThrusterAllocator:
    return ThrusterAllocator(load_vehicle_params())


def test_zero_wrench_gives_zero_setpoints(alloc):
    assert np.array_equal(alloc.allocate(np.zeros(6)), np.zeros(alloc.n_thrusters))


def test_pure_surge_is_shared_equally_by_the_two_surge_thrusters(alloc):
    u = alloc.allocate([70.0, 0, 0, 0, 0, 0])
    names = [t.name for t in load_vehicle_params().thrusters]
    by_name = dict(zip(names, u, strict=True))
    assert by_name["surge_port"] == pytest.approx(0.5)          # 35 N = 140 N * 0.5^2
    assert by_name["surge_starboard"] == pytest.approx(0.5)
    assert by_name["sway"] == pytest.approx(0.0, abs=1e-6)


def test_pure_heave_splits_between_bow_and_stern_without_a_pitch_moment(alloc):
    w = alloc.wrench(alloc.allocate([0, 0, 100.0, 0, 0, 0]))
    assert w[2] == pytest.approx(100.0)
    assert w[4] == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5))
def test_a_feasible_wrench_is_reproduced_exactly(alloc, fractions):
    # Any wrench the thrusters can produce within their limits: B @ f with |f_i| <= f_max.
    f = np.asarray(fractions) * alloc.max_thrust_n
    wrench = alloc.B @ f
    u = alloc.allocate(wrench)
    assert np.all(np.abs(u) <= 1.0)
    assert alloc.last_scale == 1.0
    np.testing.assert_allclose(alloc.wrench(u), wrench, atol=1e-6)


@pytest.mark.parametrize("wrench", [
    [1000.0, 0, 0, 0, 0, 0],
    [400.0, 100.0, -300.0, 0, 0, 60.0],
    [0, 0, 0, 0, 0, 200.0],
    [-250.0, 250.0, 0, 0, 0, -50.0],
])
def test_an_infeasible_wrench_is_scaled_down_keeping_its_direction(alloc, wrench):
    wrench = np.asarray(wrench)
    u = alloc.allocate(wrench)
    assert np.max(np.abs(u)) == pytest.approx(1.0)           # the busiest thruster is at full setpoint
    assert alloc.last_scale < 1.0
    got = alloc.wrench(u)
    # The least-squares wrench for this request (the request itself if in range), times the scale.
    expected = alloc.B @ (alloc.B_pinv @ wrench) * alloc.last_scale
    np.testing.assert_allclose(got, expected, atol=1e-6)
    cos = got @ expected / (np.linalg.norm(got) * np.linalg.norm(expected))
    assert cos == pytest.approx(1.0, abs=1e-12)


def test_sway_with_zero_roll_moment_loses_almost_nothing_to_the_sway_roll_coupling(alloc):
    w = alloc.wrench(alloc.allocate([0, 100.0, 0, 0, 0, 0]))
    assert w[1] == pytest.approx(100.0, rel=1e-3)


def test_setpoint_and_thrust_maps_are_inverse_and_odd():
    f_max = np.array([140.0, 140.0, 70.0])
    u = np.array([-0.8, 0.25, 1.0])
    f = setpoint_to_thrust(u, f_max)
    np.testing.assert_allclose(f, [-140 * 0.64, 140 * 0.0625, 70.0])
    np.testing.assert_allclose(thrust_to_setpoint(f, f_max), u)
