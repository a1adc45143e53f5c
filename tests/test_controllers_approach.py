"""The approach laws, eqs. (5)-(6) of Palomeras et al. (IROS 2014), at known points."""

from __future__ import annotations

import math

import pytest

from iauv.controllers.approach import (
    approach_command,
    approach_surge,
    heading_error,
    heading_to_waypoint,
    horizontal_distance,
    waypoint_reached,
)
from iauv.controllers.config import load_gains


@pytest.mark.parametrize("waypoint, bearing", [
    ((10.0, 0.0, 0.0), 0.0),              # due north
    ((0.0, 10.0, 0.0), math.pi / 2),      # due east (NED: y east)
    ((-10.0, 0.0, 0.0), math.pi),         # due south
    ((0.0, -10.0, 0.0), -math.pi / 2),    # due west
    ((3.0, 3.0, 5.0), math.pi / 4),       # depth does not matter
])
def test_eq5_heading_to_waypoint_is_the_ned_bearing(waypoint, bearing):
    assert heading_to_waypoint((0.0, 0.0, 2.0), waypoint) == pytest.approx(bearing)


def test_eq5_uses_differences_so_the_vehicle_position_matters():
    assert heading_to_waypoint((5.0, 5.0, 0.0), (5.0, 8.0, 0.0)) == pytest.approx(math.pi / 2)


def test_heading_error_is_bearing_minus_yaw_wrapped_the_short_way():
    # Bearing -3.0 rad (just west of south), yaw +3.0 rad: the short way round is +0.283 rad.
    pos, wp = (0.0, 0.0, 0.0), (math.cos(-3.0), math.sin(-3.0), 0.0)
    assert heading_error(pos, 3.0, wp) == pytest.approx(2 * math.pi - 6.0)
    assert heading_error(pos, -3.0, wp) == pytest.approx(0.0, abs=1e-12)


def test_eq6_far_away_on_heading_gives_max_surge():
    assert approach_surge(10.0, 0.0) == pytest.approx(0.6)


def test_eq6_distance_ramp_below_approach_factor_metres():
    assert approach_surge(2.0, 0.0) == pytest.approx(0.3)       # min(2/4, 1) * 1 * 0.6
    assert approach_surge(4.0, 0.0) == pytest.approx(0.6)
    assert approach_surge(0.0, 0.0) == 0.0


def test_eq6_heading_ramp_and_gate():
    assert approach_surge(8.0, 0.15) == pytest.approx(0.3)      # 1 * (1 - 0.15/0.3) * 0.6
    assert approach_surge(2.0, -0.15) == pytest.approx(0.15)    # symmetric in the heading error
    assert approach_surge(8.0, 0.2999) > 0.0
    assert approach_surge(8.0, 0.3) == 0.0                      # gate: |e| >= angle_error
    assert approach_surge(8.0, -1.0) == 0.0


def test_eq6_explicit_parameters_override_the_configured_ones():
    assert approach_surge(3.0, 0.1, angle_error_rad=0.5, approach_factor=6.0, max_surge_mps=1.0) == \
        pytest.approx(0.5 * 0.8 * 1.0)


def test_configured_defaults_are_the_papers():
    a = load_gains().approach
    assert (a.angle_error_rad, a.approach_factor, a.max_surge_mps, a.waypoint_tolerance_m) == \
        (0.3, 4.0, 0.6, 0.5)


def test_waypoint_reached_within_half_a_metre_in_three_dimensions():
    wp = (10.0, 5.0, 3.0)
    assert waypoint_reached((10.3, 5.3, 3.0), wp)                 # 0.42 m
    assert not waypoint_reached((10.3, 5.3, 3.3), wp)             # 0.52 m, the depth counts
    assert not waypoint_reached((10.5, 5.0, 3.0), wp)             # exactly 0.5 m: not below
    assert waypoint_reached((10.9, 5.0, 3.0), wp, tolerance_m=1.0)


def test_approach_command_combines_heading_depth_and_surge():
    cmd = approach_command((0.0, 0.0, 2.0), 0.1, (8.0, 0.0, 4.5))
    assert cmd.desired_yaw_rad == pytest.approx(0.0)
    assert cmd.depth_m == pytest.approx(4.5)
    assert cmd.heading_error_rad == pytest.approx(-0.1)
    assert cmd.distance_m == pytest.approx(horizontal_distance((0, 0, 2), (8, 0, 4.5)))
    assert cmd.surge_mps == pytest.approx(1.0 * (1 - 0.1 / 0.3) * 0.6)


def test_negative_distance_is_rejected():
    with pytest.raises(ValueError):
        approach_surge(-1.0, 0.0)
