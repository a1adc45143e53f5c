"""The EKF-SLAM navigation filter (Palomeras et al., IROS 2014, sec. III, eqs. 1-4).

The consistency tests drive the filter with the stub world's own sensors (DVL, AHRS, depth: white noise at
their configured rates) while the vehicle moves under an open-loop thruster schedule in front of the panel.
Panel detections are generated from the true geometry plus Gaussian noise drawn with the filter's default
detection covariance (the perception module is tested on its own).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from iauv.errors import ConfigError
from iauv.estimators.config import EKF_CONFIG_PATH, EkfConfig, load_ekf_config
from iauv.estimators.ekf_slam import (
    EkfSlam,
    landmark_measurement,
    landmark_observation,
    landmark_observation_noise,
    rpy_rates_to_world,
    world_to_rpy_rates,
)
from iauv.geometry import R_to_rpy, inv_T, make_T, pose_to_T, rpy_to_R, wrap_angle
from iauv.vehicles.hal import DepthReading, DvlReading, GpsReading, LandmarkEstimate, NavigationEstimate
from iauv.vehicles.stub.config import load_stub_config
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import Imperfections, Scenario
from iauv.vehicles.stub.world import StubWorld

# Readings stamped with the time they measured (the white-noise sensors here have no latency); the delayed
# DVL readings of ekf.yaml's dvl_latency_s have their own tests.
CONFIG = load_ekf_config().model_copy(update={"dvl_latency_s": 0.0})
# The filter's AHRS noise set to the stub's (roll/pitch 0.1 deg, yaw 0.5 deg; vehicles/config/sensors.yaml).
STUB_AHRS_CONFIG = CONFIG.model_copy(update={"ahrs_std_rad": [0.0017, 0.0017, 0.0087]})
STUB = load_stub_config()
# White-noise sensors and the nominal plant: the filter models white noise only, so its consistency (NEES)
# is checked against that; with the stub's biases and drift (docs/stub.md) it is not consistent.
SCENARIO = Scenario(name="white_noise", imperfections=Imperfections(sensors=False, thrusters=False,
                                                                     plant=False))
DETECTION_PERIOD_S = 0.2      # 5 Hz panel detections (front camera, docs/parameters.md, "Cameras")


# ---------------------------------------------------------------------------------------------------------
# A run in the stub world


def _setpoints(t_s: float, phase: np.ndarray) -> np.ndarray:
    """Open-loop thruster schedule: slow sinusoids in surge, sway, heave and yaw (differential surge),
    about +-0.8 m of travel, keeping the vehicle 2-4 m in front of the panel."""
    surge = 0.15 * math.sin(2 * math.pi * t_s / 25.0 + phase[0])
    yaw = 0.06 * math.sin(2 * math.pi * t_s / 17.0 + phase[1])
    sway = 0.25 * math.sin(2 * math.pi * t_s / 19.0 + phase[2])
    heave = 0.10 * math.sin(2 * math.pi * t_s / 23.0 + phase[3])
    return np.array([surge - yaw, surge + yaw, heave, heave, sway])


def _stub_run(rng: np.random.Generator, *, duration_s: float, config: EkfConfig = STUB_AHRS_CONFIG,
              initial_std_m: float = 0.3, landmark: bool = True, record_every_s: float = DETECTION_PERIOD_S):
    """One run; returns (times, NEES of the [p, v] block, xy standard deviation, filter, world)."""
    rng_world, rng_init, rng_det, rng_sched = rng.spawn(4)
    start = RigidBodyState.at([2.5, 0.0, 3.0], 0.0)
    world = StubWorld(STUB, SCENARIO, rng_world, start=start)
    T_world_panel = world.T_world_panel
    ekf = EkfSlam(config, start.eta[:3] + rng_init.normal(0.0, initial_std_m, 3), initial_std_m, 0.0)
    phase = rng_sched.uniform(0.0, 2 * np.pi, 4)
    std_detection = np.sqrt(np.diag(ekf.R_landmark))
    rpy = np.zeros(3)
    next_record = record_every_s
    times, nees, std_xy = [], [], []
    while world.t_s < duration_s - 1e-9:
        world.step(_setpoints(world.t_s, phase))
        for reading in world.read_ahrs():
            rpy = reading.rpy_rad
            ekf.predict_to(reading.t_s, rpy)
        for reading in world.read_dvl():
            ekf.update_dvl(reading, rpy)
        for reading in world.read_depth():
            ekf.update_depth(reading)
        if world.t_s >= next_record - 1e-9:
            next_record += record_every_s
            truth = world.state
            if landmark:
                T_world_body = pose_to_T(truth.eta[:3], truth.eta[3:])
                z = landmark_observation(inv_T(T_world_body) @ T_world_panel, rpy)
                ekf.update_landmark(world.t_s, z + rng_det.normal(0.0, 1.0, 6) * std_detection, None, rpy)
            e = np.concatenate([truth.eta[:3] - ekf.x[0:3, 0], truth.nu[:3] - ekf.x[3:6, 0]])
            times.append(world.t_s)
            nees.append(float(e @ np.linalg.solve(ekf.P[:6, :6], e)))
            std_xy.append(math.sqrt(ekf.P[0, 0] + ekf.P[1, 1]))
    return np.array(times), np.array(nees), np.array(std_xy), ekf, world


def test_monte_carlo_nees_is_within_95_percent_bounds_and_panel_is_mapped_to_centimetres():
    runs = 50
    results = [_stub_run(rng, duration_s=60.0) for rng in np.random.default_rng(2014).spawn(runs)]
    nees = np.array([r[1] for r in results])                 # runs x time steps
    anees = nees.mean(axis=0)                                # average NEES over runs, per time step
    lo, hi = chi2.ppf([0.025, 0.975], 6 * runs) / runs       # 95 % bounds of the average of 50 chi2(6)
    assert lo < anees.mean() < hi
    assert np.mean((anees > lo) & (anees < hi)) >= 0.9       # ~95 % expected for a consistent filter
    for _, _, _, ekf, world in results:
        assert ekf.mapped
        truth = world.state
        T_world_panel = world.T_world_panel
        # What docking uses: the panel relative to the vehicle, in the world axes.
        relative_est = ekf.x[6:9, 0] - ekf.x[0:3, 0]
        relative_true = T_world_panel[:3, 3] - truth.eta[:3]
        assert np.linalg.norm(relative_est - relative_true) < 0.03
        yaw_error = wrap_angle(ekf.x[11, 0] - R_to_rpy(T_world_panel[:3, :3])[2])
        assert abs(yaw_error) < math.radians(0.5)
        assert ekf.forced_updates == 0
    # The absolute map inherits the vehicle's initial uncertainty (0.3 m): consistent, not better.
    map_errors = np.array([r[3].x[6:9, 0] - r[4].T_world_panel[:3, 3] for r in results])
    map_nees = [e @ np.linalg.solve(r[3].P[6:9, 6:9], e) for e, r in zip(map_errors, results, strict=True)]
    assert chi2.ppf(0.025, 3 * runs) / runs < np.mean(map_nees) < chi2.ppf(0.975, 3 * runs) / runs


def test_xy_covariance_grows_without_the_panel_and_stays_bounded_with_it():
    """The paper's claim (sec. III): submerged, without GPS, the x-y uncertainty grows; observing the
    panel keeps it bounded."""
    rng_without, rng_with = np.random.default_rng(7).spawn(2)
    t, _, std_without, ekf_without, _ = _stub_run(rng_without, duration_s=240.0, initial_std_m=0.01,
                                                  landmark=False, record_every_s=1.0)
    _, _, std_with, ekf_with, _ = _stub_run(rng_with, duration_s=240.0, initial_std_m=0.01,
                                            landmark=True, record_every_s=1.0)
    assert not ekf_without.mapped and ekf_with.mapped
    # Without the panel the x-y uncertainty only grows ...
    assert np.all(np.diff(std_without) > 0.0)
    # ... and its variance keeps growing at an undiminished rate (a random walk: no bound in sight).
    var = {s: std_without[np.searchsorted(t, s - 1e-6)] ** 2 for s in (60.0, 120.0, 180.0, 240.0)}
    assert var[240.0] - var[180.0] > 0.8 * (var[120.0] - var[60.0]) > 0.0
    assert std_without[-1] > 2.5 * std_without[0]
    # With the panel observed it levels off (at the map's own absolute uncertainty) and stays there.
    assert np.all(np.abs(std_with[60:] - std_with[60]) < 0.002)
    assert std_with[-1] < 0.6 * std_without[-1]
    # And the vehicle relative to the panel is known to centimetres.
    A = np.hstack([-np.eye(3), np.zeros((3, 3)), np.eye(3), np.zeros((3, 3))])
    assert math.sqrt(np.trace(A @ ekf_with.P @ A.T)) < 0.03


# ---------------------------------------------------------------------------------------------------------
# A small synthetic drive for the unit tests (no world needed)

PANEL_T = pose_to_T([6.0, 0.0, 3.0], [0.0, 0.0, 0.0])
RPY = np.array([0.01, -0.02, 0.1])


def _mapped_filter(structured: bool = True, seconds: float = 10.0, config: EkfConfig = CONFIG) -> EkfSlam:
    """A filter that has been hovering 4 m in front of the panel, seeing it at 5 Hz."""
    rng = np.random.default_rng(3)
    ekf = EkfSlam(config, [2.0, 0.0, 3.0], 0.2, 0.0, structured=structured)
    T_world_body = pose_to_T([2.0, 0.0, 3.0], RPY)
    z_true = landmark_observation(inv_T(T_world_body) @ PANEL_T, RPY)
    std = np.sqrt(np.diag(ekf.R_landmark))
    for k in range(1, int(seconds * 5) + 1):
        t = 0.2 * k
        ekf.update_dvl(DvlReading(t, rng.normal(0.0, 0.003, 3), 0.003), RPY)
        ekf.update_depth(DepthReading(t, 3.0 + rng.normal(0.0, 0.01), 0.01))
        ekf.update_landmark(t, z_true + rng.normal(0.0, 1.0, 6) * std, None, RPY)
    return ekf


def test_a_grossly_wrong_detection_is_rejected_and_leaves_the_estimate_unchanged():
    ekf = _mapped_filter()
    t = ekf.t_s + 0.2
    ekf.predict_to(t, RPY)
    x_before, P_before = ekf.x.copy(), ekf.P.copy()
    z_wrong = landmark_observation(inv_T(pose_to_T([2.0, 0.0, 3.0], RPY)) @ PANEL_T, RPY)
    z_wrong[1] += 0.8                                # a false match 0.8 m to the side
    assert ekf.update_landmark(t, z_wrong, None, RPY) is False
    assert ekf.rejected_outliers == 1
    np.testing.assert_array_equal(ekf.x, x_before)
    np.testing.assert_array_equal(ekf.P, P_before)
    z_flipped = z_wrong.copy()
    z_flipped[1] -= 0.8
    z_flipped[5] += math.radians(20.0)               # right place, orientation 20 deg off
    assert ekf.update_landmark(t, z_flipped, None, RPY) is False
    np.testing.assert_array_equal(ekf.x, x_before)
    assert ekf.landmark_rejections_in_a_row == 2
    # A good detection is still taken.
    z_good = landmark_observation(inv_T(pose_to_T([2.0, 0.0, 3.0], RPY)) @ PANEL_T, RPY)
    assert ekf.update_landmark(t, z_good, None, RPY) is True
    assert ekf.landmark_rejections_in_a_row == 0


def test_landmark_detections_are_never_forced_through_the_gate_but_a_persistent_disagreement_remaps():
    ekf = _mapped_filter()
    n = ekf.config.remap_after_rejections
    z_wrong = landmark_observation(inv_T(pose_to_T([2.0, 0.0, 3.0], RPY)) @ PANEL_T, RPY)
    z_wrong[0] += 1.0
    lx_before = ekf.x[6:9].copy()
    for _ in range(n - 1):
        t = ekf.t_s + 0.2
        ekf.update_dvl(DvlReading(t, np.zeros(3), 0.003), RPY)
        ekf.update_depth(DepthReading(t, 3.0, 0.01))
        assert ekf.update_landmark(t, z_wrong, None, RPY) is False
    assert ekf.rejected_outliers == n - 1 and ekf.forced_updates == 0 and ekf.remaps == 0
    np.testing.assert_allclose(ekf.x[6:9], lx_before, atol=0.01)   # moved only by the good DVL/depth
    # The n-th disagreeing detection in a row: the map is wrong, the panel is mapped again from it.
    assert ekf.update_landmark(ekf.t_s + 0.2, z_wrong, None, RPY) is True
    assert ekf.remaps == 1 and ekf.mapped
    np.testing.assert_allclose(ekf.x[6, 0] - lx_before[0, 0], 1.0, atol=0.05)


def _force_a_depth_jump(ekf: EkfSlam, depth_m: float) -> None:
    """Depth readings that jump by a metre: rejected, then forced through the gate (relock)."""
    for k in range(ekf.config.relock_after_rejections + 1):
        applied = ekf.update_depth(DepthReading(ekf.t_s + 0.2, depth_m, 0.01))
        assert applied is (k == ekf.config.relock_after_rejections)


def _disagreeing_detection() -> np.ndarray:
    z = landmark_observation(inv_T(pose_to_T([2.0, 0.0, 3.0], RPY)) @ PANEL_T, RPY)
    z[0] += 1.0
    return z


@pytest.mark.parametrize("structured", [True, False])
def test_after_a_navigation_transient_a_few_disagreeing_detections_remap_the_panel(structured):
    ekf = _mapped_filter(structured)
    assert not ekf.map_in_doubt
    relative_before = ekf.x[6:9, 0] - ekf.x[0:3, 0]
    _force_a_depth_jump(ekf, 4.0)
    assert ekf.forced_updates == 1 and ekf.map_in_doubt and ekf.map_shifts == 1
    # The mapped panel moved with the vehicle: where it is relative to the vehicle is what it was (but
    # for the few predictions on the way).
    assert ekf.x[2, 0] > 3.3
    np.testing.assert_allclose(ekf.x[6:9, 0] - ekf.x[0:3, 0], relative_before, atol=0.01)   # 1 m jump
    n = ekf.config.remap_after_transient_rejections
    assert n < ekf.config.remap_after_rejections
    z_wrong = _disagreeing_detection()
    for _ in range(n - 1):
        assert ekf.update_landmark(ekf.t_s + 0.2, z_wrong, None, RPY) is False
    assert ekf.remaps == 0
    assert ekf.update_landmark(ekf.t_s + 0.2, z_wrong, None, RPY) is True
    assert ekf.remaps == 1 and not ekf.map_in_doubt
    # Mapped again from that detection: the panel is where it says, relative to the vehicle's estimate.
    z_p = np.asarray(z_wrong, dtype=float).reshape(6)[0:3]
    np.testing.assert_allclose(ekf.x[6:9, 0] - ekf.x[0:3, 0], rpy_to_R(RPY) @ z_p, atol=1e-9)


def test_a_detection_that_agrees_with_the_map_ends_the_doubt():
    ekf = _mapped_filter()
    _force_a_depth_jump(ekf, 4.0)
    assert ekf.map_in_doubt
    t = ekf.t_s + 0.2
    ekf.predict_to(t, RPY)
    assert ekf.update_landmark(t, ekf.landmark_prediction(RPY), None, RPY) is True
    assert not ekf.map_in_doubt
    z_wrong = _disagreeing_detection()
    for _ in range(ekf.config.remap_after_transient_rejections):
        assert ekf.update_landmark(ekf.t_s + 0.2, z_wrong, None, RPY) is False
    assert ekf.remaps == 0


def test_a_forced_velocity_update_leaves_the_map_trusted():
    """A DVL relock (a velocity step the model takes for an outlier: a collision) is no jump of the
    position estimate."""
    ekf = _mapped_filter()
    for _ in range(ekf.config.relock_after_rejections + 1):
        ekf.update_dvl(DvlReading(ekf.t_s + 0.2, np.array([-1.5, 0.0, 0.0]), 0.003), RPY)
    assert ekf.forced_updates == 1 and not ekf.map_in_doubt and ekf.map_shifts == 0


def test_forgetting_the_landmark_lets_the_next_detection_map_it_afresh():
    ekf = _mapped_filter()
    moved = PANEL_T @ pose_to_T([0.0, 0.5, 0.0], [0.0, 0.0, 0.0])
    z_moved = landmark_observation(inv_T(pose_to_T([2.0, 0.0, 3.0], RPY)) @ moved, RPY)
    assert ekf.update_landmark(ekf.t_s + 0.2, z_moved, None, RPY) is False
    ekf.forget_landmark()
    assert not ekf.mapped
    assert ekf.update_landmark(ekf.t_s + 0.2, z_moved, None, RPY) is True
    assert ekf.mapped
    np.testing.assert_allclose(ekf.x[7, 0] - ekf.x[1, 0], 0.5, atol=0.05)


def test_dvl_relocks_after_a_real_velocity_jump():
    ekf = EkfSlam(CONFIG, [0.0, 0.0, 3.0], 0.1, 0.0)
    t = 0.0
    for k in range(30):                                    # speeding up to 1 m/s
        t += 0.2
        assert ekf.update_dvl(DvlReading(t, np.array([min(1.0, 0.05 * (k + 1)), 0.0, 0.0]), 0.003), RPY)
    for k in range(CONFIG.relock_after_rejections + 1):   # the vehicle hits something and stops
        t += 0.2
        applied = ekf.update_dvl(DvlReading(t, np.zeros(3), 0.003), RPY)
        assert applied is (k == CONFIG.relock_after_rejections)
    assert ekf.forced_updates == 1
    assert abs(ekf.x[3, 0]) < 0.01


def test_stale_measurements_are_dropped_and_counted():
    ekf = EkfSlam(CONFIG, [0.0, 0.0, 3.0], 0.1, 0.0)
    assert ekf.update_dvl(DvlReading(1.0, np.array([0.2, 0.0, 0.0]), 0.003), RPY)
    x_before, P_before = ekf.x.copy(), ekf.P.copy()
    assert ekf.update_dvl(DvlReading(0.9, np.array([0.5, 0.0, 0.0]), 0.003), RPY) is False
    assert ekf.update_depth(DepthReading(0.5, 2.0, 0.01)) is False
    assert ekf.update_gps(GpsReading(0.99, np.array([5.0, 5.0]), 0.5)) is False
    assert ekf.update_landmark(0.1, np.zeros(6), None, RPY) is False
    assert ekf.dropped_stale == 4
    assert not ekf.mapped
    np.testing.assert_array_equal(ekf.x, x_before)
    np.testing.assert_array_equal(ekf.P, P_before)
    assert ekf.t_s == 1.0
    # A measurement at exactly the state's time is not stale.
    assert ekf.update_depth(DepthReading(1.0, 3.0, 0.01))
    assert ekf.dropped_stale == 4


def _swaying_surge(t_s: float) -> np.ndarray:
    return np.array([0.2 + 0.1 * math.sin(t_s), 0.02, -0.01])


def _event_stream(rng: np.random.Generator, duration_s: float, latency_s: float, velocity=_swaying_surge):
    """A filter's calls over ``duration_s`` in the order they arrive: AHRS predictions at 20 Hz, depth and
    panel detections at 5 Hz stamped when taken, DVL readings at 5 Hz that measured ``velocity(t_m)`` at
    their time ``t_m`` but arrive ``latency_s`` later, stamped on arrival. Each is (arrival, order, name,
    args)."""
    events = []
    for k in range(int(duration_s * 20)):
        t = 0.05 * (k + 1)
        rpy = np.array([0.01, -0.02, 0.3 + 0.1 * math.sin(t)]) + rng.normal(0.0, 0.002, 3)
        events.append((t, 0, "predict_to", (t, rpy)))
        if k % 4 == 3:
            events.append((t, 2, "update_depth", (DepthReading(t, 3.0 + rng.normal(0.0, 0.01), 0.01),)))
            z = np.array([2.0 - 0.05 * t, 0.1, 0.0, 0.0, 0.0, 0.3]) + rng.normal(0.0, 0.01, 6)
            events.append((t, 3, "update_landmark", (t, z, None, rpy)))
        if k % 4 == 1:
            t_m = t + 0.013                     # between AHRS samples: no ties with the other calls
            v = velocity(t_m) + rng.normal(0.0, 0.003, 3)
            events.append((t_m + latency_s, 1, "update_dvl", (DvlReading(t_m + latency_s, v, 0.003),)))
    return sorted(events, key=lambda e: (e[0], e[1]))


def _feed(ekf: EkfSlam, events) -> None:
    rpy = np.zeros(3)
    for _, _, name, args in events:
        if name == "predict_to":
            rpy = args[1]
        getattr(ekf, name)(*args, rpy) if name == "update_dvl" else getattr(ekf, name)(*args)


def _in_time_and_late(structured: bool, latency_s: float, position_std_m: float = 0.1):
    """Two filters alike but for the DVL's latency: one fed readings in time, one told they come late."""
    in_time = EkfSlam(CONFIG, [0.0, 0.0, 3.0], position_std_m, 0.0, structured=structured)
    late = EkfSlam(CONFIG.model_copy(update={"dvl_latency_s": latency_s}), [0.0, 0.0, 3.0], position_std_m,
                   0.0, structured=structured)
    return in_time, late


@pytest.mark.parametrize("structured", [True, False])
def test_a_delayed_dvl_reading_gives_the_filter_that_received_it_in_time(structured):
    # The same readings, once stamped with their measurement time and fed in time, once 0.1 s late
    # (stamped on arrival) to a filter that knows the DVL's latency: the journal's re-filtering gives the
    # same filter, gate decisions included.
    latency_s = 0.1
    in_time, late = _in_time_and_late(structured, latency_s)
    _feed(in_time, _event_stream(np.random.default_rng(7), 20.0, 0.0))
    _feed(late, _event_stream(np.random.default_rng(7), 20.0, latency_s))
    assert late.refiltered == 100 and late.dropped_stale == 0     # every DVL reading came late
    assert late.mapped and in_time.mapped
    for ekf in (in_time, late):
        ekf.predict_to(20.2, np.zeros(3))
    np.testing.assert_allclose(late.x, in_time.x, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(late.P, in_time.P, rtol=0.0, atol=1e-12)
    assert late.rejected_outliers == in_time.rejected_outliers


@pytest.mark.parametrize("structured", [True, False])
def test_a_rejected_streak_of_delayed_dvl_readings_is_taken_back_as_readings_in_time_are(structured):
    # The vehicle heaves up at 0.5 m/s from t = 6 s, a step the constant-velocity model cannot follow: the
    # gate rejects the first readings and forces the fourth through. Late by 0.1 s, to a filter that knows
    # the latency, the streak must be taken back exactly as the in-time filter takes it back (not taken
    # back, the estimate coasted at the old velocity: the homing's heave limit cycle, docs/stub.md).
    def heave_step(t_s: float) -> np.ndarray:
        return np.array([0.2, 0.0, -0.5 if t_s > 6.0 else 0.0])

    latency_s = 0.1
    in_time, late = _in_time_and_late(structured, latency_s)
    _feed(in_time, _event_stream(np.random.default_rng(3), 10.0, 0.0, heave_step))
    _feed(late, _event_stream(np.random.default_rng(3), 10.0, latency_s, heave_step))
    assert late.refiltered_streaks == in_time.refiltered_streaks >= 1
    assert late.rejected_outliers == in_time.rejected_outliers
    assert late.forced_updates == in_time.forced_updates >= 1
    for ekf in (in_time, late):
        ekf.predict_to(10.2, np.zeros(3))
    np.testing.assert_allclose(late.x, in_time.x, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(late.P, in_time.P, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("structured", [True, False])
def test_three_delayed_dvl_spikes_stay_rejected_as_readings_in_time_do(structured):
    # Three spikes in a row, then steady readings again: the reading after them passes the gate on its own
    # (it is not forced) and disagrees with the spikes, so the streak was spikes and is not taken back. A
    # filter fed the readings 0.1 s late must decide as the in-time one does (it took the streak back
    # whenever it had reached the relock count, forcing the spikes in).
    latency_s = 0.1
    in_time, late = _in_time_and_late(structured, latency_s, position_std_m=0.05)
    rpy = np.zeros(3)
    for ekf, delay_s in ((in_time, 0.0), (late, latency_s)):
        events = [(0.05 * k, 0, "predict_to", (0.05 * k, rpy)) for k in range(1, 201)]
        for j in range(1, 48):
            t_m = 0.2 * j + 0.013
            speed = 2.0 if j in (20, 21, 22) else 0.2
            events.append((t_m + delay_s, 1, "update_dvl",
                           (DvlReading(t_m + delay_s, np.array([speed, 0.0, 0.0]), 0.003),)))
        _feed(ekf, sorted(events, key=lambda e: (e[0], e[1])))
    assert CONFIG.relock_after_rejections == 3
    assert late.rejected_outliers == in_time.rejected_outliers == 3
    assert late.refiltered_streaks == in_time.refiltered_streaks == 0
    assert late.forced_updates == in_time.forced_updates == 0
    for ekf in (in_time, late):
        ekf.predict_to(10.0, rpy)
        assert abs(ekf.x[3, 0] - 0.2) < 1e-3
    np.testing.assert_allclose(late.x, in_time.x, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(late.P, in_time.P, rtol=0.0, atol=1e-12)


def test_a_dvl_reading_older_than_the_journal_is_dropped_as_stale():
    ekf = EkfSlam(CONFIG.model_copy(update={"dvl_latency_s": 0.1}), [0.0, 0.0, 3.0], 0.1, 0.0)
    for k in range(1, 21):
        ekf.predict_to(0.05 * k, RPY)
    assert ekf.update_dvl(DvlReading(1.0, np.array([0.2, 0.0, 0.0]), 0.003), RPY)    # measured at 0.9
    assert ekf.refiltered == 1
    x_before, P_before = ekf.x.copy(), ekf.P.copy()
    assert ekf.update_dvl(DvlReading(0.75, np.array([0.2, 0.0, 0.0]), 0.003), RPY) is False   # at 0.65
    assert ekf.dropped_stale == 1
    np.testing.assert_array_equal(ekf.x, x_before)
    np.testing.assert_array_equal(ekf.P, P_before)
    assert ekf.t_s == pytest.approx(1.0)


def test_measurements_are_predicted_to_their_own_time():
    ekf = EkfSlam(CONFIG, [0.0, 0.0, 3.0], 0.1, 0.0)
    ekf.update_dvl(DvlReading(0.2, np.array([0.5, 0.0, 0.0]), 0.001), [0.0, 0.0, 0.0])
    x_at = ekf.x[0, 0]
    ekf.update_depth(DepthReading(2.2, 3.0, 0.01))
    assert ekf.t_s == pytest.approx(2.2)
    assert ekf.x[0, 0] - x_at == pytest.approx(ekf.x[3, 0] * 2.0, rel=1e-6)   # 2 s at the DVL's speed


@pytest.mark.parametrize("structured", [True, False])
def test_flat_row_and_column_measurements_give_the_same_update(structured):
    results = []
    for shape in [(6,), (6, 1), (1, 6)]:
        ekf = _mapped_filter(structured=structured, seconds=2.0)
        z = landmark_observation(inv_T(pose_to_T([2.01, 0.0, 3.0], RPY)) @ PANEL_T, RPY).reshape(shape)
        assert ekf.update_landmark(ekf.t_s + 0.2, z, None, RPY)
        assert ekf.x.shape == (12, 1) and ekf.P.shape == (12, 12)
        results.append(ekf.x.copy())
    np.testing.assert_array_equal(results[0], results[1])
    np.testing.assert_array_equal(results[0], results[2])


def test_wrongly_sized_measurements_are_refused():
    ekf = _mapped_filter(seconds=1.0)
    with pytest.raises(ValueError, match="expected 6 values"):
        ekf.update_landmark(ekf.t_s + 0.2, np.zeros(5), None, RPY)
    with pytest.raises(ValueError, match="expected 6 values"):
        ekf.update_landmark(ekf.t_s + 0.2, np.zeros((2, 3)), None, RPY)
    with pytest.raises(ValueError, match="6 x 6"):
        ekf.update_landmark(ekf.t_s + 0.2, np.zeros(6), np.eye(3), RPY)
    with pytest.raises(ValueError, match="expected 3 values"):
        ekf.update_dvl(DvlReading(ekf.t_s + 0.2, np.zeros((3, 3)), 0.003), RPY)


def test_a_flat_z_would_corrupt_a_plain_filterpy_update():
    """Why the filter reshapes z: filterpy broadcasts a flat z against the (m, 1) prediction."""
    kf = ExtendedKalmanFilter(dim_x=12, dim_z=3)
    H = np.zeros((3, 12))
    H[:, 3:6] = np.eye(3)
    kf.update(np.array([0.1, 0.2, 0.3]), HJacobian=lambda x: H, Hx=lambda x: H @ x, R=np.eye(3) * 1e-4)
    assert kf.x.shape != (12, 1)


def test_a_non_finite_measurement_is_rejected():
    ekf = _mapped_filter(seconds=1.0)
    ekf.predict_to(ekf.t_s + 0.2, RPY)
    x_before = ekf.x.copy()
    assert ekf.update_dvl(DvlReading(ekf.t_s, np.array([np.nan, 0.0, 0.0]), 0.003), RPY) is False
    assert ekf.rejected_outliers == 1
    np.testing.assert_array_equal(ekf.x, x_before)
    assert np.all(np.isfinite(ekf.P))
    fresh = EkfSlam(CONFIG, [0.0, 0.0, 3.0], 0.1, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        fresh.update_landmark(0.1, np.full(6, np.nan), None, RPY)


def test_covariance_stays_symmetric_positive_definite_over_a_long_run():
    rng = np.random.default_rng(11)
    ekf = EkfSlam(CONFIG, [0.0, 0.0, 3.0], 0.5, 0.0)
    position = np.array([0.0, 0.0, 3.0])
    velocity = np.array([0.2, 0.05, 0.0])
    t = 0.0
    worst_asymmetry, worst_eigenvalue = 0.0, np.inf
    for k in range(1, 20 * 60 * 20 + 1):            # 20 minutes of AHRS at 20 Hz
        t = k * 0.05
        rpy = np.array([0.0, 0.0, 0.3 * math.sin(0.01 * t)])
        position = position + rpy_to_R(rpy) @ velocity * 0.05
        ekf.predict_to(t, rpy)
        if k % 4 == 0:
            ekf.update_dvl(DvlReading(t, velocity + rng.normal(0.0, 0.003, 3), 0.003), rpy)
            ekf.update_depth(DepthReading(t, position[2] + rng.normal(0.0, 0.01), 0.01))
        if k % 4 == 2 and (k // 2000) % 2 == 0:       # the panel in view for 100 s out of every 200 s
            T_body_panel = inv_T(pose_to_T(position, rpy)) @ PANEL_T
            ekf.update_landmark(t, landmark_observation(T_body_panel, rpy) + rng.normal(0.0, 0.01, 6),
                                None, rpy)
        if k % 997 == 0:
            P = ekf.P
            worst_asymmetry = max(worst_asymmetry, np.abs(P - P.T).max() / np.abs(P).max())
            worst_eigenvalue = min(worst_eigenvalue, np.linalg.eigvalsh(P).min())
    assert worst_asymmetry < 1e-12
    assert worst_eigenvalue > 0.0
    assert ekf.covariance_repairs == 0
    assert ekf.mapped and ekf.rejected_outliers < 20


# ---------------------------------------------------------------------------------------------------------
# The equations themselves


def test_structured_filter_matches_the_filterpy_reference_step_for_step():
    rng = np.random.default_rng(5)
    fast = EkfSlam(STUB_AHRS_CONFIG, [1.0, -1.0, 3.0], 0.3, 0.0, structured=True)
    ref = EkfSlam(STUB_AHRS_CONFIG, [1.0, -1.0, 3.0], 0.3, 0.0, structured=False)
    position = np.array([1.0, -1.0, 3.0])
    velocity = np.array([0.3, -0.1, 0.05])
    T_body_camera = make_T(rpy_to_R([0.0, 0.1, 0.05]), [0.6, 0.0, 0.3])
    C_detection = np.diag([0.004, 0.003, 0.01, 0.01, 0.008, 0.006]) ** 2
    for k in range(1, 401):
        t = 0.05 * k
        rpy = np.array([0.02, -0.01, 0.4 + 0.2 * math.sin(0.3 * t)])
        if k == 300:
            velocity = velocity + np.array([1.0, 0.0, 0.0])   # a real jump: the DVL must relock (forced)
        position = position + rpy_to_R(rpy) @ velocity * 0.05
        for ekf in (fast, ref):
            ekf.predict_to(t, rpy)
        readings = []
        if k % 4 == 0:
            readings.append(("dvl", DvlReading(t, velocity + rng.normal(0.0, 0.003, 3), 0.003)))
            readings.append(("depth", DepthReading(t, position[2] + rng.normal(0.0, 0.01), 0.01)))
        if k % 20 == 0:
            readings.append(("gps", GpsReading(t, position[:2] + rng.normal(0.0, 0.5, 2), 0.5)))
        if k % 4 == 2:
            T_body_panel = inv_T(pose_to_T(position, rpy)) @ PANEL_T
            if k % 8 == 2:                           # the configured default noise
                z, R = landmark_observation(T_body_panel, rpy) + rng.normal(0, 0.01, 6), None
            else:                                    # a detection's own covariance
                z, R = landmark_measurement(T_body_camera, inv_T(T_body_camera) @ T_body_panel, C_detection,
                                            rpy)
                z = z + rng.normal(0.0, 0.005, 6)
            if k == 202:
                z[0] += 2.0                          # one outlier: both must reject it
            readings.append(("landmark", (z, R)))
        for kind, reading in readings:
            applied = []
            for ekf in (fast, ref):
                if kind == "dvl":
                    applied.append(ekf.update_dvl(reading, rpy))
                elif kind == "depth":
                    applied.append(ekf.update_depth(reading))
                elif kind == "gps":
                    applied.append(ekf.update_gps(reading))
                else:
                    applied.append(ekf.update_landmark(t, reading[0], reading[1], rpy))
            assert applied[0] == applied[1]
        np.testing.assert_allclose(fast.x, ref.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.P, ref.P, rtol=0, atol=1e-11)
        assert np.array_equal(fast.P, fast.P.T)      # the fast path keeps P exactly symmetric
    # The landmark outlier stays rejected; the DVL readings rejected at the jump were re-taken when the
    # streak ended in a forced one (re-filtered: no longer counted as outliers).
    assert fast.rejected_outliers == ref.rejected_outliers >= 1
    assert fast.forced_updates == ref.forced_updates >= 1
    assert fast.refiltered_streaks == ref.refiltered_streaks == 1


def _f(x: np.ndarray, rpy: np.ndarray, t: float, n: np.ndarray | None = None) -> np.ndarray:
    """Eq. (2) written out literally, as the reference for F and Q."""
    n = np.zeros(3) if n is None else n
    R = rpy_to_R(rpy)
    out = x.copy()
    out[0:3] = x[0:3] + R @ (x[3:6] * t + n * t * t / 2.0)
    out[3:6] = x[3:6] + n * t
    return out


def _numeric_jacobian(fun, x0: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    f0 = fun(x0)
    J = np.zeros((f0.size, x0.size))
    for i in range(x0.size):
        d = np.zeros_like(x0)
        d[i] = eps
        J[:, i] = (fun(x0 + d) - fun(x0 - d)) / (2 * eps)
    return J


def test_transition_F_and_Q_follow_eq_2():
    config = CONFIG.model_copy(update={"ahrs_std_rad": [0.0, 0.0, 0.0],
                                       "acceleration_noise_std_mps2": [0.1, 0.2, 0.3]})
    ekf = EkfSlam(config, [1.0, 2.0, 3.0], 0.1, 0.0)
    ekf.x[3:6, 0] = [0.4, -0.2, 0.1]
    rpy, t = np.array([0.05, -0.1, 1.2]), 0.3
    F, Q = ekf.transition(t, rpy)
    x0 = ekf.x[:, 0].copy()
    np.testing.assert_allclose(F, _numeric_jacobian(lambda x: _f(x, rpy, t), x0), atol=1e-8)
    G = _numeric_jacobian(lambda n: _f(x0, rpy, t, n), np.zeros(3))
    np.testing.assert_allclose(Q, G @ np.diag([0.01, 0.04, 0.09]) @ G.T, atol=1e-12)
    # The structured prediction is x = F x, P = F P F^T + Q.
    P0 = ekf.P.copy()
    ekf.predict_to(t, rpy)
    np.testing.assert_allclose(ekf.x[:, 0], F @ x0, atol=1e-12)
    np.testing.assert_allclose(ekf.P, F @ P0 @ F.T + Q, atol=1e-12)


def test_prediction_adds_the_ahrs_noise_through_the_rotation():
    ekf = EkfSlam(CONFIG, [1.0, 2.0, 3.0], 0.1, 0.0)
    ekf.x[3:6, 0] = [0.4, -0.2, 0.1]
    rpy, t = np.array([0.05, -0.1, 1.2]), 0.3
    _, Q = ekf.transition(t, rpy)
    x0 = ekf.x[:, 0].copy()
    Ja = _numeric_jacobian(lambda a: _f(x0, a, t)[0:3], rpy)
    G = _numeric_jacobian(lambda n: _f(x0, rpy, t, n), np.zeros(3))
    expected = G @ np.diag(np.square(CONFIG.acceleration_noise_std_mps2)) @ G.T
    expected[0:3, 0:3] += Ja @ np.diag(np.square(CONFIG.ahrs_std_rad)) @ Ja.T
    np.testing.assert_allclose(Q, expected, atol=1e-11)    # (the central differences' rounding)
    # The structured prediction applies the same F and Q, AHRS term included.
    F, _ = ekf.transition(t, rpy)
    P0 = ekf.P.copy()
    ekf.predict_to(t, rpy)
    np.testing.assert_allclose(ekf.P, F @ P0 @ F.T + Q, rtol=0, atol=1e-15)


def _h(x: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """Eqs. (3)-(4): the landmark in the vehicle frame and its orientation in the world."""
    return np.concatenate([rpy_to_R(rpy).T @ (x[6:9] - x[0:3]), x[9:12]])


def test_landmark_observation_matrix_is_eq_4_and_the_jacobian_of_h():
    ekf = _mapped_filter(seconds=1.0)
    rpy = np.array([0.03, -0.05, 2.5])
    H = ekf.landmark_jacobian(rpy)
    Rt = rpy_to_R(rpy).T
    np.testing.assert_array_equal(H[0:3, 0:3], -Rt)
    np.testing.assert_array_equal(H[0:3, 6:9], Rt)
    np.testing.assert_array_equal(H[3:6, 9:12], np.eye(3))
    assert not H[:, 3:6].any() and not H[0:3, 9:12].any() and not H[3:6, 0:9].any()
    x0 = ekf.x[:, 0].copy()
    np.testing.assert_allclose(H, _numeric_jacobian(lambda x: _h(x, rpy), x0), atol=1e-8)
    np.testing.assert_allclose(ekf.landmark_prediction(rpy)[:, 0], _h(x0, rpy), atol=1e-12)


def test_landmark_noise_adds_the_ahrs_error_through_both_halves_of_the_measurement():
    ekf = _mapped_filter(seconds=1.0)
    T_body_panel = pose_to_T([3.8, 0.4, -0.2], [0.02, 0.01, -0.3])
    rpy = np.array([0.03, -0.05, 0.7])
    z = landmark_observation(T_body_panel, rpy)
    x0 = ekf.x[:, 0].copy()

    def residual_of_attitude(a):                     # y = z(a) - h(x, a): both depend on the AHRS
        return np.concatenate([-_h(x0, a)[0:3], landmark_observation(T_body_panel, a)[3:6]])

    Ja = _numeric_jacobian(residual_of_attitude, rpy)
    expected = Ja @ np.diag(np.square(CONFIG.ahrs_std_rad)) @ Ja.T
    np.testing.assert_allclose(ekf.landmark_noise(z, rpy, np.zeros((6, 6))), expected, atol=1e-12)
    exact = ekf.landmark_noise(z, rpy, np.zeros((6, 6)))
    np.testing.assert_allclose(ekf.landmark_noise(z, rpy, np.eye(6)), exact + np.eye(6), atol=1e-15)


def test_euler_rate_matrix_and_its_inverse():
    rpy = np.array([0.2, -0.4, 1.9])
    W = rpy_rates_to_world(rpy)
    d = np.array([1e-6, -2e-6, 1.5e-6])
    dR = rpy_to_R(rpy + d) @ rpy_to_R(rpy).T          # ~ I + [W d]x
    w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / 2.0
    np.testing.assert_allclose(w, W @ d, atol=1e-11)
    np.testing.assert_allclose(world_to_rpy_rates(rpy) @ W, np.eye(3), atol=1e-12)


def test_landmark_is_initialised_from_its_first_detection_with_the_vehicle_uncertainty():
    config = CONFIG.model_copy(update={"ahrs_std_rad": [0.0, 0.0, 0.0],
                                       "landmark_initial_position_std_floor_m": 0.0,
                                       "landmark_initial_rpy_std_floor_rad": 0.0})
    ekf = EkfSlam(config, [2.0, 0.5, 3.0], [0.3, 0.2, 0.1], 0.0)
    rpy = np.array([0.01, 0.02, 0.4])
    T_body_panel = inv_T(pose_to_T([2.0, 0.5, 3.0], rpy)) @ PANEL_T
    z = landmark_observation(T_body_panel, rpy)
    R = np.diag([0.04, 0.02, 0.02, 0.01, 0.01, 0.02]) ** 2
    assert not ekf.mapped and ekf.estimate(rpy, np.zeros(3)).landmark is None
    assert ekf.update_landmark(0.0, z, R, rpy)
    assert ekf.mapped
    np.testing.assert_allclose(ekf.x[6:9, 0], PANEL_T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(ekf.x[9:12, 0], [0.0, 0.0, 0.0], atol=1e-12)
    P = ekf.P
    Rot = rpy_to_R(rpy)
    P_pp = np.diag([0.09, 0.04, 0.01])
    np.testing.assert_allclose(P[6:9, 6:9], P_pp + Rot @ R[:3, :3] @ Rot.T, atol=1e-15)
    np.testing.assert_allclose(P[6:9, 0:3], P_pp, atol=1e-15)          # l_p = p + Rot z_p
    np.testing.assert_allclose(P[9:12, 9:12], R[3:, 3:], atol=1e-15)
    assert not P[9:12, 0:9].any()
    assert np.linalg.eigvalsh(P).min() > 0.0
    landmark = ekf.estimate(rpy, np.zeros(3)).landmark
    assert isinstance(landmark, LandmarkEstimate)
    np.testing.assert_allclose(landmark.covariance, P[6:12, 6:12])


def test_landmark_initial_covariance_includes_ahrs_error_and_respects_the_floor():
    ekf = EkfSlam(CONFIG, [2.0, 0.5, 3.0], 0.001, 0.0)
    rpy = np.array([0.0, 0.0, 0.4])
    z = landmark_observation(inv_T(pose_to_T([2.0, 0.5, 3.0], rpy)) @ PANEL_T, rpy)
    ekf.update_landmark(0.0, z, np.diag([1e-8] * 6), rpy)
    P_ll = ekf.P[6:12, 6:12]
    # 4 m away, 0.5 deg of yaw error moves the mapped panel ~3.5 cm across the line of sight.
    sight = PANEL_T[:3, 3] - [2.0, 0.5, 3.0]
    across = np.array([-sight[1], sight[0], 0.0]) / np.linalg.norm(sight[:2])
    assert math.sqrt(across @ P_ll[0:3, 0:3] @ across) == pytest.approx(
        math.hypot(0.0087 * np.linalg.norm(sight[:2]), 0.001), rel=0.02)
    # Floors: no standard deviation below 1 cm / 0.5 deg.
    assert np.all(np.sqrt(np.diag(P_ll))[0:3] >= CONFIG.landmark_initial_position_std_floor_m - 1e-12)
    assert np.all(np.sqrt(np.diag(P_ll))[3:6] >= CONFIG.landmark_initial_rpy_std_floor_rad - 1e-12)


def test_landmark_observation_is_the_panel_in_the_body_frame_and_its_world_orientation():
    T_world_body = pose_to_T([1.0, 2.0, 3.0], [0.05, -0.02, 2.8])
    T_world_panel = pose_to_T([6.0, 0.5, 3.2], [0.0, 0.0, -2.9])
    z = landmark_observation(inv_T(T_world_body) @ T_world_panel, [0.05, -0.02, 2.8])
    np.testing.assert_allclose(z[0:3], T_world_body[:3, :3].T @ (T_world_panel[:3, 3] - T_world_body[:3, 3]))
    np.testing.assert_allclose(z[3:6], [0.0, 0.0, -2.9], atol=1e-12)
    with pytest.raises(ValueError):
        landmark_observation(np.eye(3), [0.0, 0.0, 0.0])


def test_detection_covariance_is_carried_into_the_landmark_measurement_noise():
    layout_T_body_camera = pose_to_T([0.45, 0.0, -0.15], [0.0, 0.0, 0.0]) @ np.array(
        [[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    rpy = np.array([0.02, -0.03, 0.8])
    T_cp = pose_to_T([0.1, -0.05, 3.0], [1.4, 0.1, 1.5])   # panel 3 m ahead, in the optical frame
    C = np.diag([0.01, 0.01, 0.03, 0.02, 0.02, 0.01]) ** 2
    C[0, 4] = C[4, 0] = 0.5 * 0.01 * 0.02                     # correlated, as a PnP covariance is

    def z_of(delta):
        """The measurement of the detection perturbed as the detectors' covariance is defined:
        position + delta[:3], rotation exp([delta[3:]]x) R (a rotation vector about the camera axes)."""
        dR = cv2.Rodrigues(np.asarray(delta[3:], dtype=float).reshape(3, 1))[0]
        T = make_T(dR @ T_cp[:3, :3], T_cp[:3, 3] + delta[:3])
        return landmark_observation(layout_T_body_camera @ T, rpy)

    J = _numeric_jacobian(z_of, np.zeros(6))
    R = landmark_observation_noise(layout_T_body_camera, T_cp, C, rpy)
    np.testing.assert_allclose(R, J @ C @ J.T, atol=1e-12)
    with pytest.raises(ValueError):
        landmark_observation_noise(np.eye(4), np.eye(4), np.eye(3), rpy)


def test_landmark_yaw_residual_is_wrapped_across_pi():
    ekf = EkfSlam(CONFIG, [0.0, 0.0, 3.0], 0.05, 0.0)
    rpy = np.array([0.0, 0.0, math.pi - 0.01])
    T_world_panel = pose_to_T([-4.0, 0.0, 3.0], [0.0, 0.0, math.pi - 0.002])
    T_body_panel = inv_T(pose_to_T([0.0, 0.0, 3.0], rpy)) @ T_world_panel
    assert ekf.update_landmark(0.0, landmark_observation(T_body_panel, rpy), None, rpy)
    T_world_panel_2 = pose_to_T([-4.0, 0.0, 3.0], [0.0, 0.0, -math.pi + 0.002])   # 0.004 rad further
    z = landmark_observation(inv_T(pose_to_T([0.0, 0.0, 3.0], rpy)) @ T_world_panel_2, rpy)
    assert ekf.update_landmark(0.2, z, None, rpy)
    assert abs(wrap_angle(ekf.x[11, 0] - math.pi)) < 0.003
    assert -math.pi <= ekf.x[11, 0] < math.pi


def test_gps_and_depth_pull_the_position_to_the_fixes():
    ekf = EkfSlam(CONFIG, [0.0, 0.0, 0.2], 5.0, 0.0)
    for k in range(1, 31):
        ekf.update_gps(GpsReading(float(k), np.array([10.0, -4.0]), 0.5))
        ekf.update_depth(DepthReading(float(k), 0.2, 0.01))
        ekf.update_dvl(DvlReading(float(k), np.zeros(3), 0.003), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(ekf.x[0:3, 0], [10.0, -4.0, 0.2], atol=0.2)
    assert math.sqrt(ekf.P[0, 0]) < 0.5 / math.sqrt(30) * 1.5


def test_estimate_reports_the_state_and_passes_the_attitude_through():
    ekf = _mapped_filter(seconds=2.0)
    nav = ekf.estimate(RPY, [0.01, 0.02, 0.03])
    assert isinstance(nav, NavigationEstimate)
    assert nav.t_s == ekf.t_s
    np.testing.assert_array_equal(nav.position_m, ekf.x[0:3, 0])
    np.testing.assert_array_equal(nav.velocity_mps, ekf.x[3:6, 0])
    np.testing.assert_array_equal(nav.rpy_rad, RPY)
    np.testing.assert_array_equal(nav.angular_velocity_radps, [0.01, 0.02, 0.03])
    np.testing.assert_array_equal(nav.position_covariance, ekf.P[0:3, 0:3])
    assert nav.landmark is not None
    np.testing.assert_array_equal(nav.landmark.position_m, ekf.x[6:9, 0])
    nav.position_m[0] = 99.0                          # a copy: the filter is not touched
    assert ekf.x[0, 0] != 99.0


def test_estimate_gives_the_landmark_position_covariance_relative_to_the_vehicle():
    ekf = _mapped_filter(seconds=2.0)
    rel = ekf.estimate(RPY, np.zeros(3)).landmark.relative_position_covariance
    # Cov(l - p) from the joint covariance of [p, l]: D P D^T with D = [-I, I].
    D = np.hstack([-np.eye(3), np.eye(3)])
    joint = ekf.P[np.ix_([0, 1, 2, 6, 7, 8], [0, 1, 2, 6, 7, 8])]
    np.testing.assert_allclose(rel, D @ joint @ D.T, rtol=1e-12, atol=1e-15)
    # Mapping put the vehicle's own uncertainty into the map: relative to the vehicle, the panel is known
    # better than in absolute terms.
    assert np.trace(rel) < np.trace(ekf.P[6:9, 6:9])


def test_config_file_errors_are_located(tmp_path):
    path = tmp_path / "ekf.yaml"
    text = EKF_CONFIG_PATH.read_text()
    path.write_text(text.replace("gate_probability: 0.999", "gate_probability: 1.5"))
    with pytest.raises(ConfigError, match=r"ekf.yaml:\d+:\d+: 'gate_probability'"):
        load_ekf_config(path)
    path.write_text(text + "\nbogus_noise: 1\n")
    with pytest.raises(ConfigError, match=r"unknown key 'bogus_noise'"):
        load_ekf_config(path)


T_BODY_FRONT_CAMERA = pose_to_T([0.45, 0.0, -0.15], [0.0, 0.0, 0.0]) @ np.array(
    [[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def test_landmark_measurement_is_the_observation_and_its_noise_together():
    rng = np.random.default_rng(7)
    T_body_camera = T_BODY_FRONT_CAMERA
    for _ in range(20):
        rpy = rng.normal(0.0, [0.05, 0.05, 1.5])
        T_camera_panel = pose_to_T(rng.normal(0.0, 1.0, 3) + [0.0, 0.0, 3.0], rng.normal(0.0, 0.4, 3))
        A = rng.normal(0.0, 0.01, (6, 6))
        C = A @ A.T + np.eye(6) * 1e-6
        z, R = landmark_measurement(T_body_camera, T_camera_panel, C, rpy)
        assert np.allclose(z, landmark_observation(T_body_camera @ T_camera_panel, rpy), atol=1e-12)

        def z_of(delta, T_cp=T_camera_panel, rpy=rpy):
            """The observation of the detection perturbed as the detectors' covariance is defined."""
            dR = cv2.Rodrigues(np.asarray(delta[3:], dtype=float).reshape(3, 1))[0]
            T = make_T(dR @ T_cp[:3, :3], T_cp[:3, 3] + delta[:3])
            return landmark_observation(T_body_camera @ T, rpy)

        J = _numeric_jacobian(z_of, np.zeros(6))      # R is the detection's noise carried through z
        np.testing.assert_allclose(R, J @ C @ J.T, atol=1e-11)
        assert landmark_measurement(T_body_camera, T_camera_panel, None, rpy)[1] is None


def test_attitude_given_as_a_list_of_integers_gives_the_same_filter_as_floats():
    runs = []
    for rpy in ([0, 0, 1], np.array([0.0, 0.0, 1.0])):
        ekf = EkfSlam(STUB_AHRS_CONFIG, [1.0, 2.0, 3.0], 0.2, 0.0)
        ekf.update_dvl(DvlReading(0.2, np.array([0.3, 0.0, 0.0]), 0.003), rpy)
        ekf.predict_to(1.0, rpy)
        runs.append((ekf.x.copy(), ekf.P.copy()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[0][0][0, 0] > 1.0 + 0.1       # it moved: 0.3 m/s along a heading of 1 rad


@pytest.mark.parametrize("structured", [True, False])
@pytest.mark.parametrize("ends, acceleration_std, speed_mps, predict_every", [
    ("forced", 0.3, 0.35, 1),      # AHRS predictions at 20 Hz: the covariance grows slowly, the 4th is forced
    ("accepted", 0.6, 0.5, 4),     # predictions and depth at the DVL's 5 Hz only: the 2nd at zero is let in
])
def test_a_rejected_dvl_streak_that_was_real_is_taken_back_exactly(structured, ends, acceleration_std,
                                                                    speed_mps, predict_every):
    # A vehicle stops dead (the probes hit the seats): the gate rejects the first readings at zero. The
    # streak ends in a reading forced through the gate, or in one the grown covariance lets in and that
    # agrees with the rejected ones; either way the filter takes them back. It must end exactly where a
    # filter that had accepted every reading ends (one with the DVL never gated), and its position must
    # not coast on at the old speed.
    config = CONFIG.model_copy(update={"acceleration_noise_std_mps2": [acceleration_std] * 3})
    gated = EkfSlam(config, [0.0, 0.0, 3.0], 0.05, 0.0, structured=structured)
    ungated = EkfSlam(config.model_copy(update={"relock_after_rejections": 0}), [0.0, 0.0, 3.0], 0.05, 0.0,
                      structured=structured)
    rng = np.random.default_rng(11)
    rpy = np.zeros(3)
    position_x = 0.0
    for k in range(1, 121):
        t = 0.05 * k
        speed = speed_mps if t <= 4.0 else 0.0
        position_x += speed * 0.05
        if k % predict_every == 0:
            for ekf in (gated, ungated):
                ekf.predict_to(t, rpy)
        if k % 4 == 0:
            reading = DvlReading(t, np.array([speed, 0.0, 0.0]) + rng.normal(0.0, 0.003, 3), 0.003)
            for ekf in (gated, ungated):
                ekf.update_dvl(reading, rpy)
        if k % max(2, predict_every) == 0:
            depth = DepthReading(t, 3.0 + rng.normal(0.0, 0.01), 0.01)
            for ekf in (gated, ungated):
                ekf.update_depth(depth)
    assert gated.refiltered_streaks == 1 and gated.rejected_outliers == 0
    assert gated.forced_updates == 1          # the take-back's first reading, whichever way the streak ended
    np.testing.assert_array_equal(gated.x, ungated.x)
    np.testing.assert_array_equal(gated.P, ungated.P)
    # At 5 Hz the stop falls between two readings: up to 0.2 s of coasting (7-10 cm) is the DVL's; without
    # the take-back each rejected reading added 0.2 s more.
    assert abs(gated.x[0, 0] - position_x) < 0.06 * speed_mps / 0.35


def test_a_lone_dvl_spike_stays_rejected():
    ekf = EkfSlam(CONFIG, [0.0, 0.0, 3.0], 0.05, 0.0)
    rpy = np.zeros(3)
    for k in range(1, 41):
        t = 0.2 * k
        ekf.predict_to(t, rpy)
        speed = 2.0 if k == 20 else 0.2               # one spike among steady readings
        ekf.update_dvl(DvlReading(t, np.array([speed, 0.0, 0.0]), 0.003), rpy)
    assert ekf.rejected_outliers == 1 and ekf.refiltered_streaks == 0 and ekf.forced_updates == 0
    assert abs(ekf.x[3, 0] - 0.2) < 1e-3
