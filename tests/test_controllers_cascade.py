"""The cascade controller (controllers/cascade.py), its PID (controllers/pid.py) and its configuration
(controllers/config.py): request handling and expiry, the loops' behaviour, and closed-loop step
responses and station keeping on the stub's dynamics (vehicles/stub/dynamics.py) at the 10 Hz control rate."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from iauv.controllers.cascade import CascadeController
from iauv.controllers.config import DEFAULT_GAINS_PATH, load_gains
from iauv.controllers.merge import ControlMode, RequestConflictError
from iauv.controllers.pid import PID
from iauv.errors import ConfigError
from iauv.vehicles.hal import MotionRequest, Priority, RequestKind, axes_mask
from iauv.vehicles.params import load_vehicle_params

X, Y, Z, ROLL, PITCH, YAW = range(6)
AT_REST = ([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])


def req(kind, values, axes, requester="test", stamp_s=0.0, expiry_s=0.3, priority=Priority.NORMAL):
    return MotionRequest(kind, tuple(float(v) for v in values), axes_mask(*axes), requester,
                         priority=priority, stamp_s=stamp_s, expiry_s=expiry_s)


@pytest.fixture
def ctl() -> CascadeController:
    return CascadeController(load_gains(), load_vehicle_params())


# ---- configuration ----------------------------------------------------------------------------------


def test_packaged_gains_carry_the_girona500_velocity_limits():
    g = load_gains()
    np.testing.assert_allclose(g.max_velocity.as_body_vector(), [0.5, 0.2, 0.5, 0.0, 0.0, 0.3])


def test_an_unknown_key_in_a_gains_file_is_a_located_config_error(tmp_path):
    text = DEFAULT_GAINS_PATH.read_text().replace(
        "max_request_age_s:", "max_request_age_s: 1.0\nmax_requets_age_s:", 1)
    bad = tmp_path / "gains.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=r"gains\.yaml:\d+:\d+: unknown key 'max_requets_age_s'"):
        load_gains(bad)


def test_a_negative_gain_is_a_config_error(tmp_path):
    text = DEFAULT_GAINS_PATH.read_text().replace(
        "u: {kp: 300.0", "u: {kp: -300.0", 1)
    bad = tmp_path / "gains.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match="velocity.u.kp"):
        load_gains(bad)


# ---- PID ----------------------------------------------------------------------------------------------


def test_pid_does_not_wind_up_while_saturated():
    pid = PID(kp=1.0, ki=1.0, output_limit=2.0)
    for _ in range(100):                    # a long time pinned at the limit by a large error
        assert pid.update(error=5.0, measurement=0.0, dt_s=0.1) == 2.0
    # As soon as the error reverses, the output leaves the limit (a wound-up integral would hold it).
    assert pid.update(error=-1.0, measurement=6.0, dt_s=0.1) < 2.0
    assert pid.integral <= 2.0


def test_pid_derivative_acts_on_the_measurement_so_a_setpoint_step_gives_no_kick():
    pid = PID(kp=0.0, kd=10.0)
    pid.update(error=0.0, measurement=1.0, dt_s=0.1)
    assert pid.update(error=5.0, measurement=1.0, dt_s=0.1) == 0.0        # setpoint jumped by 5
    assert pid.update(error=4.9, measurement=1.1, dt_s=0.1) == pytest.approx(-10.0)   # 1 m/s rise


def test_pid_uses_a_measured_rate_when_given_one():
    pid = PID(kp=1.0, kd=2.0)
    assert pid.update(error=1.0, measurement=0.0, dt_s=0.1, measurement_rate=0.5) == pytest.approx(0.0)


def test_pid_integral_stops_growing_when_a_later_stage_cuts_its_output():
    pid = PID(kp=1.0, ki=1.0)
    pid.update(error=1.0, measurement=0.0, dt_s=0.1)
    pid.limit_output(0.5)                    # only half of the 1.1 was applied downstream
    assert pid.integral == 0.0
    pid.update(error=0.2, measurement=0.0, dt_s=0.1)
    pid.limit_output(0.22)                   # all of it applied: the integral keeps its step
    assert pid.integral == pytest.approx(0.02)


def test_pid_reset_forgets_the_integral():
    pid = PID(kp=0.0, ki=1.0)
    pid.update(error=1.0, measurement=0.0, dt_s=1.0)
    assert pid.integral == pytest.approx(1.0)
    pid.reset()
    assert pid.integral == 0.0
    assert pid.update(error=0.0, measurement=0.0, dt_s=1.0) == 0.0


# ---- requests, expiry, modes -------------------------------------------------------------------------


def test_no_request_at_all_means_zero_thrust(ctl):
    u = ctl.update(0.0, *AT_REST)
    assert np.array_equal(u, np.zeros(5))
    assert np.array_equal(ctl.last_wrench_n, np.zeros(6))


def test_an_unrenewed_request_expires_and_thrust_drops_to_zero(ctl):
    ctl.request(req(RequestKind.TWIST, (0.3, 0, 0, 0, 0, 0), ("x",), stamp_s=0.0, expiry_s=0.3))
    t = 0.0
    while t <= 0.3 + 1e-9:
        assert np.any(ctl.update(t, *AT_REST) != 0.0), f"thrust expected at t={t}"
        t = round(t + 0.1, 10)
    assert np.array_equal(ctl.update(0.4, *AT_REST), np.zeros(5))
    assert len(ctl.active_requests()) == 0
    assert ctl.modes == [None] * 6


def test_renewing_a_request_keeps_it_in_force(ctl):
    for k in range(20):
        t = 0.1 * k
        ctl.request(req(RequestKind.TWIST, (0.3, 0, 0, 0, 0, 0), ("x",), stamp_s=t))
        ctl.update(t, *AT_REST)
        assert ctl.modes[X] is ControlMode.TWIST
    assert len(ctl.active_requests()) == 1


def test_no_request_outlives_max_request_age_whatever_its_expiry(ctl):
    age = ctl.gains.max_request_age_s
    ctl.request(req(RequestKind.WRENCH, (35, 0, 0, 0, 0, 0), ("x",), stamp_s=0.0, expiry_s=1000.0))
    assert ctl.update(age, *AT_REST)[0] > 0
    assert np.array_equal(ctl.update(age + 0.1, *AT_REST), np.zeros(5))


def test_cancel_drops_every_request_of_a_requester(ctl):
    ctl.request(req(RequestKind.POSE, (0, 0, 5, 0, 0, 0), ("z", "yaw"), requester="approach"))
    ctl.request(req(RequestKind.TWIST, (0.3, 0, 0, 0, 0, 0), ("x",), requester="approach"))
    ctl.request(req(RequestKind.WRENCH, (0, 10, 0, 0, 0, 0), ("y",), requester="other"))
    ctl.cancel("approach")
    assert [r.requester for r in ctl.active_requests(0.0)] == ["other"]
    ctl.update(0.0, *AT_REST)
    assert ctl.modes == [None, ControlMode.WRENCH, None, None, None, None]


def test_a_conflicting_pose_request_is_refused_and_the_earlier_one_stays_in_force(ctl):
    ctl.request(req(RequestKind.POSE, (0, 0, 5, 0, 0, 0), ("z",), requester="a"))
    with pytest.raises(RequestConflictError):
        ctl.request(req(RequestKind.POSE, (0, 0, 6, 0, 0, 0), ("z",), requester="b"))
    ctl.update(0.0, *AT_REST)
    assert ctl.last_command.dofs[Z].pose == pytest.approx(5.0)


def test_a_renewal_with_a_new_goal_replaces_the_old_request_instead_of_conflicting(ctl):
    ctl.request(req(RequestKind.POSE, (0, 0, 5, 0, 0, 0), ("z",), requester="a", stamp_s=0.0))
    ctl.request(req(RequestKind.POSE, (0, 0, 6, 0, 0, 0), ("z",), requester="a", stamp_s=0.1))
    ctl.update(0.1, *AT_REST)
    assert ctl.last_command.dofs[Z].pose == pytest.approx(6.0)
    assert len(ctl.active_requests()) == 1


def test_the_command_in_force_is_always_the_merge_of_the_active_requests(ctl):
    # The controller reuses its last merge while renewals ask for the same thing; whatever the sequence of
    # renewals, changes and expiries, what it acts on must equal a fresh merge of the requests in force.
    from iauv.controllers.merge import merge_requests

    rng = np.random.default_rng(3)
    kinds = [(RequestKind.POSE, ("z", "yaw")), (RequestKind.TWIST, ("x",)), (RequestKind.WRENCH, ("y",))]
    changes = 0
    previous = None
    for k in range(300):
        t = round(0.1 * k, 10)
        for i, (kind, axes) in enumerate(kinds):
            if rng.random() < 0.7:                  # renewed this tick, sometimes with a new value
                value = float(rng.choice([0.2, 0.4]))
                priority = Priority.NORMAL if rng.random() < 0.9 else Priority.SAFETY_HIGH
                ctl.request(req(kind, (value, value, value, 0, 0, value), axes, requester=f"b{i}", stamp_s=t,
                                priority=priority))
        ctl.update(t, *AT_REST)
        expected = merge_requests(ctl.active_requests(t), t)
        assert ctl.last_command == expected, f"at t={t}"
        changes += previous is not None and expected != previous
        previous = expected
    assert changes > 50          # the sequence really exercised changes of the merged command


def test_a_wrench_request_is_applied_directly_and_allocated(ctl):
    ctl.request(req(RequestKind.WRENCH, (35, 0, 0, 0, 0, 0), ("x",)))
    u = ctl.update(0.0, *AT_REST)
    assert ctl.last_wrench_n[X] == pytest.approx(35.0)
    np.testing.assert_allclose(ctl.allocator.wrench(u)[[0, 1, 2, 5]], [35.0, 0, 0, 0], atol=1e-9)


def test_requests_on_roll_and_twist_requests_on_pitch_are_ignored(ctl):
    ctl.request(req(RequestKind.WRENCH, (0, 0, 0, 20, 0, 0), ("roll",), requester="a"))
    ctl.request(req(RequestKind.POSE, (0, 0, 0, 0.3, 0, 0), ("roll",), requester="b"))
    ctl.request(req(RequestKind.TWIST, (0, 0, 0, 0.1, 0.1, 0), ("roll", "pitch"), requester="c"))
    assert np.array_equal(ctl.update(0.0, *AT_REST), np.zeros(5))
    assert ctl.modes[ROLL] is None and ctl.modes[PITCH] is None


def test_a_pose_on_pitch_is_held_by_the_heave_pair_with_the_pitch_hold_gains(ctl):
    """A pose request on pitch turns on the pitch hold: pitch error -> moment (kp, and ki integrating), the
    measured pitch rate as its derivative, the heave pair making the couple; leaving the pose resets it."""
    g = ctl.gains.pitch_hold.pitch
    ctl.request(req(RequestKind.POSE, (0, 0, 0, 0, 0.0, 0), ("pitch",), requester="push"))
    pitched = ([0.0, 0.0, 5.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])   # 0.02 rad bow up
    u = ctl.update(0.0, *pitched)
    assert ctl.modes[PITCH] is ControlMode.POSE
    first = -g.kp * 0.02 - g.ki * 0.02 * ctl.gains.control_period_s
    assert ctl.last_wrench_n[PITCH] == pytest.approx(first)                 # bow down against the error
    np.testing.assert_allclose(ctl.allocator.wrench(u), [0, 0, 0, 0, first, 0], atol=1e-9)
    ctl.request(req(RequestKind.POSE, (0, 0, 0, 0, 0.0, 0), ("pitch",), requester="push", stamp_s=0.1))
    ctl.update(0.1, *pitched)
    assert ctl.last_wrench_n[PITCH] == pytest.approx(first - g.ki * 0.02 * 0.1)   # the integral grows
    ctl.cancel("push")
    ctl.update(0.2, *pitched)
    assert ctl.modes[PITCH] is None and ctl.last_wrench_n[PITCH] == 0.0
    ctl.request(req(RequestKind.POSE, (0, 0, 0, 0, 0.0, 0), ("pitch",), requester="push", stamp_s=0.3))
    ctl.update(0.3, *pitched)
    assert ctl.last_wrench_n[PITCH] == pytest.approx(first)                 # started afresh


def test_the_pitch_hold_levels_a_free_vehicle_against_a_constant_moment_without_oscillating():
    """Closed loop on the stub's 6-DoF dynamics (roll and pitch free, 0.2 s thruster lag) at the 10 Hz
    control rate: a constant 15 N m bow-up moment (about a push's seat couple, docs/stub.md "Roll and
    pitch") pitches the free vehicle by W BG's 48 N m/rad; the hold takes it back to level and keeps it
    there, crossing level at most once (overdamped by design, gains.yaml)."""
    params = load_vehicle_params()
    ctl = CascadeController(load_gains(), params)
    bank = dynamics.ThrusterBank(params)
    state = dynamics.RigidBodyState.at([0.0, 0.0, 5.0], 0.0)
    pitch_deg = []
    t = 0.0
    for _ in range(round(30.0 / CONTROL_DT_S)):
        ctl.request(req(RequestKind.POSE, (0, 0, 0, 0, 0.0, 0), ("pitch",), requester="hold", stamp_s=t))
        sp = ctl.update(t, state.eta[:3], state.eta[3:], state.nu[:3], state.nu[3:])
        for _ in range(round(CONTROL_DT_S / PHYSICS_DT_S)):
            tau = bank.step(sp, PHYSICS_DT_S) + np.array([0.0, 0.0, 0.0, 0.0, 15.0, 0.0])
            state = dynamics.dynamics_step(state, tau, (0, 0, 0), params, PHYSICS_DT_S, roll_pitch=True)
            t += PHYSICS_DT_S
        pitch_deg.append(math.degrees(state.eta[4]))
    pitch = np.array(pitch_deg)
    assert 0.5 < pitch.max() < math.degrees(15.0 / (48.0 + 144.0))   # at most a quarter of 15 / W BG
    assert pitch.min() > -0.15 * pitch.max()                  # the integrator's overshoot, about a tenth
    assert np.all(np.abs(pitch[150:]) < 0.05)                 # level from 15 s on


def test_a_requested_pitch_moment_goes_to_the_heave_pair_within_its_limit(ctl):
    """A wrench on pitch is passed on as it is: the heave pair makes it, bow against stern, and nothing
    else moves."""
    ctl.request(req(RequestKind.WRENCH, (0, 0, 0, 0, -20.0, 0), ("pitch",)))
    u = ctl.update(0.0, *AT_REST)
    assert ctl.last_wrench_n[PITCH] == -20.0 and ctl.modes[PITCH] is ControlMode.WRENCH
    np.testing.assert_allclose(ctl.allocator.wrench(u), [0, 0, 0, 0, -20.0, 0], atol=1e-9)
    names = [t.name for t in load_vehicle_params().thrusters]
    bow, stern = u[names.index("heave_bow")], u[names.index("heave_stern")]
    assert bow * stern < 0                                        # opposite thrusts: a couple
    ctl.request(req(RequestKind.WRENCH, (0, 0, 0, 0, -1000.0, 0), ("pitch",), stamp_s=0.1))
    ctl.update(0.1, *AT_REST)
    assert ctl.last_wrench_n[PITCH] == -ctl.gains.max_wrench.m_nm


def test_paper_push_drives_surge_by_wrench_and_holds_heave_and_yaw_rate_by_velocity(ctl):
    for t in (0.0, 0.1):
        ctl.request(req(RequestKind.WRENCH, (35, 0, 0, 0, 0, 0), ("x",), requester="push", stamp_s=t))
        ctl.request(req(RequestKind.TWIST, (0, 0, 0, 0, 0, 0), ("z", "yaw"), requester="push", stamp_s=t))
        ctl.update(t, [0, 0, 5], [0, 0, 0], [0, 0, 0.1], [0, 0, 0.05])      # drifting down, turning
    assert ctl.modes == [ControlMode.WRENCH, None, ControlMode.TWIST, None, None, ControlMode.TWIST]
    assert ctl.last_wrench_n[X] == pytest.approx(35.0)
    assert ctl.last_wrench_n[Z] < 0 and ctl.last_wrench_n[YAW] < 0           # both opposed
    assert ctl.last_wrench_n[Y] == 0.0


def test_yaw_error_is_wrapped_so_the_vehicle_turns_the_short_way(ctl):
    ctl.request(req(RequestKind.POSE, (0, 0, 0, 0, 0, 3.1), ("yaw",)))
    ctl.update(0.0, [0, 0, 5], [0, 0, -3.1], [0, 0, 0], [0, 0, 0])
    # 3.1 - (-3.1) wraps to -0.083 rad: turn to port (negative yaw rate), not 6.2 rad to starboard.
    assert ctl.last_twist_setpoint[YAW] < 0
    assert ctl.last_twist_setpoint[YAW] == pytest.approx(ctl.gains.pose.yaw.kp * (6.2 - 2 * math.pi))


def test_a_world_position_error_becomes_a_body_twist(ctl):
    # Heading east (yaw +90 deg), goal 1 m north: north is on the vehicle's port side, so sway left.
    ctl.request(req(RequestKind.POSE, (1, 0, 5, 0, 0, math.pi / 2), ("x", "y", "z", "yaw")))
    ctl.update(0.0, [0, 0, 5], [0, 0, math.pi / 2], [0, 0, 0], [0, 0, 0])
    sp = ctl.last_twist_setpoint
    assert sp[Y] < 0
    assert sp[X] == pytest.approx(0.0, abs=1e-9)


def test_pose_loop_velocity_setpoints_respect_the_limits_and_keep_the_direction_of_travel(ctl):
    ctl.request(req(RequestKind.POSE, (30, 40, 5, 0, 0, 0), ("x", "y", "z", "yaw")))
    ctl.update(0.0, *AT_REST)
    sp = ctl.last_twist_setpoint
    assert abs(sp[X]) <= 0.5 + 1e-12 and abs(sp[Y]) <= 0.2 + 1e-12
    assert sp[Y] == pytest.approx(0.2)                       # sway is the binding limit
    assert math.atan2(sp[Y], sp[X]) == pytest.approx(math.atan2(40, 30))


def test_requested_twists_are_clipped_to_the_velocity_limits(ctl):
    ctl.request(req(RequestKind.TWIST, (2.0, 0, 0, 0, 0, -1.0), ("x", "yaw")))
    for k in range(100):
        ctl.request(req(RequestKind.TWIST, (2.0, 0, 0, 0, 0, -1.0), ("x", "yaw"), stamp_s=0.1 * k))
        ctl.update(0.1 * k, *AT_REST)
    assert ctl.last_twist_setpoint[X] == pytest.approx(0.5)
    assert ctl.last_twist_setpoint[YAW] == pytest.approx(-0.3)


def test_velocity_integrator_resets_when_a_dof_goes_to_wrench_and_carries_over_to_pose(ctl):
    state = ([0, 0, 5], [0, 0, 0], [0.0, 0, 0], [0, 0, 0])
    slow = ([0, 0, 5], [0, 0, 0], [-0.05, 0, 0], [0, 0, 0])          # held back by something
    for k in range(10):
        ctl.request(req(RequestKind.TWIST, (0.0, 0, 0, 0, 0, 0), ("x",), stamp_s=0.1 * k))
        ctl.update(0.1 * k, *slow)
    learnt = ctl._vel_pid[X].integral
    assert learnt > 0
    ctl.cancel("test")
    ctl.request(req(RequestKind.POSE, (0, 0, 5, 0, 0, 0), ("x",), stamp_s=1.0))
    ctl.update(1.0, *state)                                        # TWIST -> POSE: kept (bumpless)
    assert ctl._vel_pid[X].integral == pytest.approx(learnt)
    ctl.cancel("test")
    ctl.request(req(RequestKind.WRENCH, (10, 0, 0, 0, 0, 0), ("x",), stamp_s=1.1))
    ctl.update(1.1, *state)                                        # POSE -> WRENCH: reset
    assert ctl._vel_pid[X].integral == 0.0


def test_going_idle_resets_the_loops(ctl):
    ctl.request(req(RequestKind.POSE, (0, 0, 6, 0, 0, 0), ("z",), stamp_s=0.0, expiry_s=0.25))
    for k in range(3):
        ctl.update(0.1 * k, *AT_REST)
    assert ctl._vel_pid[Z].integral != 0.0
    ctl.update(0.3, *AT_REST)
    assert ctl.modes[Z] is None
    assert ctl._vel_pid[Z].integral == 0.0 and ctl._pose_pid[Z].integral == 0.0


# ---- closed loop on the stub's dynamics ------------------------------------------------------------------

dynamics = pytest.importorskip("iauv.vehicles.stub.dynamics",
                               reason="the stub's dynamics module is not available")

CONTROL_DT_S = 0.1
PHYSICS_DT_S = 0.02


@dataclass
class Trace:
    t_s: np.ndarray
    eta: np.ndarray     # (n, 6)
    nu: np.ndarray      # (n, 6)


def closed_loop(requests, duration_s, start_position=(0.0, 0.0, 5.0), start_yaw=0.0, disturbance=None,
                current_ned_mps=(0.0, 0.0, 0.0), delay_periods=0, noise=None) -> Trace:
    """Run the controller at 10 Hz on the stub's dynamics (50 Hz), renewing ``requests`` every period.
    ``requests`` is a list of (kind, values, axes); ``disturbance`` an extra body wrench (6,). The
    controller sees the true state ``delay_periods`` control periods late, plus, if ``noise`` is
    ``(rng, position_m, yaw_rad, velocity_mps, rate_radps)``, Gaussian noise of those standard deviations."""
    params = load_vehicle_params()
    ctl = CascadeController(load_gains(), params)
    bank = dynamics.ThrusterBank(params)
    state = dynamics.RigidBodyState.at(list(start_position), start_yaw)
    n_sub = round(CONTROL_DT_S / PHYSICS_DT_S)
    extra = np.zeros(6) if disturbance is None else np.asarray(disturbance, dtype=float)
    ts, etas, nus = [], [], []
    seen = []
    t = 0.0
    for _ in range(round(duration_s / CONTROL_DT_S)):
        for kind, values, axes in requests:
            ctl.request(req(kind, values, axes, stamp_s=t))
        meas = [state.eta[:3].copy(), state.eta[3:].copy(), state.nu[:3].copy(), state.nu[3:].copy()]
        if noise is not None:
            rng, s_pos, s_yaw, s_vel, s_rate = noise
            meas[0] += rng.normal(0.0, s_pos, 3)
            meas[1][2] += rng.normal(0.0, s_yaw)
            meas[2] += rng.normal(0.0, s_vel, 3)
            meas[3] += rng.normal(0.0, s_rate, 3)
        seen.append(meas)
        sp = ctl.update(t, *seen[max(0, len(seen) - 1 - delay_periods)])
        for _ in range(n_sub):
            tau = bank.step(sp, PHYSICS_DT_S) + extra
            state = dynamics.dynamics_step(state, tau, current_ned_mps, params, PHYSICS_DT_S)
            t += PHYSICS_DT_S
        ts.append(t)
        etas.append(state.eta.copy())
        nus.append(state.nu.copy())
    return Trace(np.array(ts), np.array(etas), np.array(nus))


def step_metrics(t, y, start, goal, band=0.02):
    """Overshoot (fraction of the step), time to enter and stay in +-band*step, and how many times the
    response crosses out of the band on the far side (an oscillation)."""
    step = goal - start
    err = (y - goal) * np.sign(step)                  # > 0 beyond the goal
    overshoot = max(0.0, float(err.max())) / abs(step)
    outside = np.abs(y - goal) > band * abs(step)
    settle = float(t[np.nonzero(outside)[0][-1]]) if outside.any() else 0.0
    beyond = err > band * abs(step)
    excursions = int(np.sum(beyond[1:] & ~beyond[:-1]) + beyond[0])
    return overshoot, settle, excursions


HOLD = ("x", "y", "z", "yaw")


@pytest.mark.parametrize("name, goal, column, start, settle_s", [
    ("x 2 m", (2.0, 0.0, 5.0, 0, 0, 0.0), X, 0.0, 10.0),
    ("y 1 m", (0.0, 1.0, 5.0, 0, 0, 0.0), Y, 0.0, 11.0),
    ("z 1 m", (0.0, 0.0, 6.0, 0, 0, 0.0), Z, 5.0, 9.0),
    ("yaw 1 rad", (0.0, 0.0, 5.0, 0, 0, 1.0), YAW, 0.0, 6.0),
    ("x 0.2 m", (0.2, 0.0, 5.0, 0, 0, 0.0), X, 0.0, 9.0),
])
def test_pose_step_settles_without_oscillation(name, goal, column, start, settle_s):
    tr = closed_loop([(RequestKind.POSE, goal, HOLD)], duration_s=25.0)
    overshoot, settle, excursions = step_metrics(tr.t_s, tr.eta[:, column], start, goal[column])
    assert overshoot < 0.05, f"{name}: overshoot {overshoot:.1%}"
    assert excursions == 0, f"{name}: left the 2 % band on the far side"
    assert settle < settle_s, f"{name}: settled in {settle:.1f} s"
    others = [c for c in (X, Y, Z, YAW) if c != column]
    np.testing.assert_allclose(tr.eta[-1, others], np.array(goal)[others], atol=1e-3)


@pytest.mark.parametrize("name, values, axes, column, goal, settle_s", [
    ("u 0.3 m/s", (0.3, 0, 0, 0, 0, 0), ("x",), X, 0.3, 3.0),
    ("u 0.5 m/s", (0.5, 0, 0, 0, 0, 0), ("x",), X, 0.5, 3.0),
    ("r 0.2 rad/s", (0, 0, 0, 0, 0, 0.2), ("yaw",), YAW, 0.2, 5.0),
])
def test_velocity_step_settles_without_oscillation(name, values, axes, column, goal, settle_s):
    tr = closed_loop([(RequestKind.TWIST, values, axes)], duration_s=15.0)
    overshoot, settle, excursions = step_metrics(tr.t_s, tr.nu[:, column], 0.0, goal)
    assert overshoot < 0.05, f"{name}: overshoot {overshoot:.1%}"
    assert excursions <= 1, f"{name}: oscillates about the setpoint"
    assert settle < settle_s, f"{name}: settled in {settle:.1f} s"


def test_combined_homing_step_from_a_turned_start_reaches_all_four_goals():
    goal = (2.0, -1.0, 6.0, 0, 0, 0.3)
    tr = closed_loop([(RequestKind.POSE, goal, HOLD)], duration_s=30.0, start_yaw=-0.8)
    final = tr.eta[-1]
    np.testing.assert_allclose(final[[X, Y, Z]], goal[:3], atol=0.01)
    assert abs(final[YAW] - goal[5]) < math.radians(0.5)
    # Never beyond the goal by more than 10 % of the step on any axis.
    for c, start in ((X, 0.0), (Y, 0.0), (Z, 5.0), (YAW, -0.8)):
        overshoot, _, _ = step_metrics(tr.t_s, tr.eta[:, c], start, goal[c])
        assert overshoot < 0.10


def test_station_keeping_rejects_tens_of_newtons_of_disturbance():
    goal = (0.0, 0.0, 5.0, 0, 0, 0.0)
    tr = closed_loop([(RequestKind.POSE, goal, HOLD)], duration_s=30.0,
                     disturbance=[30.0, 30.0, 30.0, 0.0, 0.0, 10.0])
    err = tr.eta[:, [X, Y, Z]] - np.array(goal[:3])
    assert np.abs(err).max() < 0.15                         # pushed off by at most 15 cm
    late = tr.t_s > 15.0
    assert np.abs(err[late]).max() < 0.01                   # and back within 1 cm after 15 s
    assert np.abs(tr.eta[late, YAW]).max() < math.radians(0.5)


def test_station_keeping_holds_a_centimetre_in_a_current():
    goal = (0.0, 0.0, 5.0, 0, 0, 0.0)
    tr = closed_loop([(RequestKind.POSE, goal, HOLD)], duration_s=40.0, current_ned_mps=(0.15, -0.1, 0.0))
    late = tr.t_s > 25.0
    assert np.abs(tr.eta[late][:, [X, Y, Z]] - np.array(goal[:3])).max() < 0.01
    assert np.abs(tr.eta[late, YAW]).max() < math.radians(0.5)


def test_loops_stay_calm_with_navigation_latency_and_sensor_noise():
    # 0.2 s of latency (a 5 Hz DVL) and noise like the stub's sensors: still no limit cycle, and the pose
    # is held to about the noise level.
    goal = (2.0, 1.0, 6.0, 0, 0, 1.0)
    noise = (np.random.default_rng(7), 0.01, math.radians(0.5), 0.003, 0.002)
    tr = closed_loop([(RequestKind.POSE, goal, HOLD)], duration_s=40.0, delay_periods=2, noise=noise,
                     current_ned_mps=(0.1, 0.1, 0.0))
    late = tr.t_s > 25.0
    err = tr.eta[late][:, [X, Y, Z]] - np.array(goal[:3])
    assert np.abs(err).max() < 0.02
    assert np.abs(tr.eta[late, YAW] - goal[5]).max() < math.radians(1.0)
    for c, start in ((X, 0.0), (Y, 0.0), (Z, 5.0), (YAW, 0.0)):
        overshoot, _, _ = step_metrics(tr.t_s, tr.eta[:, c], start, goal[c])
        assert overshoot < 0.10


def test_paper_approach_law_drives_the_vehicle_to_the_approach_waypoint():
    from iauv.controllers.approach import approach_command, waypoint_reached

    params = load_vehicle_params()
    ctl = CascadeController(load_gains(), params)
    bank = dynamics.ThrusterBank(params)
    state = dynamics.RigidBodyState.at([0.0, 0.0, 2.0], 2.0)          # facing away, 2 m shallower
    waypoint = (6.0, 3.0, 4.0)
    t, reached_at = 0.0, None
    while t < 60.0:
        cmd = approach_command(state.eta[:3], state.eta[5], waypoint)
        ctl.request(req(RequestKind.POSE, (0, 0, cmd.depth_m, 0, 0, cmd.desired_yaw_rad), ("z", "yaw"),
                        requester="approach", stamp_s=t))
        ctl.request(req(RequestKind.TWIST, (cmd.surge_mps, 0, 0, 0, 0, 0), ("x",), requester="approach",
                        stamp_s=t))
        sp = ctl.update(t, state.eta[:3], state.eta[3:], state.nu[:3], state.nu[3:])
        for _ in range(5):
            tau = bank.step(sp, PHYSICS_DT_S)
            state = dynamics.dynamics_step(state, tau, (0, 0, 0), params, PHYSICS_DT_S)
            t += PHYSICS_DT_S
        if waypoint_reached(state.eta[:3], waypoint):
            reached_at = t
            break
    assert reached_at is not None, f"not reached; ended at {state.eta[:3]}"
    assert reached_at < 40.0


def test_update_from_a_navigation_estimate_matches_update_with_its_fields():
    from iauv.vehicles.hal import NavigationEstimate

    nav = NavigationEstimate(t_s=2.0, position_m=np.array([0.0, 0.0, 4.0]), rpy_rad=np.zeros(3),
                             velocity_mps=np.array([0.1, 0.0, 0.0]), angular_velocity_radps=np.zeros(3),
                             position_covariance=np.eye(3), velocity_covariance=np.eye(3))
    goal = req(RequestKind.POSE, (0, 0, 5, 0, 0, 0), ("z",), stamp_s=2.0)
    a, b = CascadeController(), CascadeController()
    a.request(goal)
    b.request(goal)
    np.testing.assert_array_equal(a.update_from_estimate(nav),
                                  b.update(2.0, [0, 0, 4.0], [0, 0, 0], [0.1, 0, 0], [0, 0, 0]))
    assert a.last_wrench_n[Z] > 0


def test_a_long_gap_between_updates_resets_the_loops(ctl):
    for k in range(5):
        ctl.request(req(RequestKind.POSE, (0, 0, 6, 0, 0, 0), ("z",), stamp_s=0.1 * k))
        ctl.update(0.1 * k, *AT_REST)
    assert ctl._vel_pid[Z].integral > 0
    gap = ctl.gains.max_update_interval_s + 0.5
    ctl.request(req(RequestKind.POSE, (0, 0, 6, 0, 0, 0), ("z",), stamp_s=0.4 + gap))
    ctl.update(0.4 + gap, *AT_REST)
    # Only one nominal period's worth of integration since the reset.
    one_period = ctl.gains.velocity.w.ki * ctl.last_twist_setpoint[Z] * ctl.gains.control_period_s
    assert ctl._vel_pid[Z].integral == pytest.approx(one_period)
