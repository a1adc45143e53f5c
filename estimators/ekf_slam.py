"""EKF-SLAM navigation with the subsea panel as the single landmark (Palomeras et al., IROS 2014, sec. III).

The filter merges DVL velocities, depth, GPS (at the surface) and detections of the panel, with the AHRS
orientation as the control input. Without GPS the vehicle's x-y uncertainty grows without bound; mapping
the panel and re-observing it keeps it bounded.

State, eq. (1)::

    x = [x y z u v w lx ly lz lphi ltheta lpsi]^T

position p = [x y z] in the world (NED), velocity v = [u v w] in the body frame, landmark (panel frame P)
position l_p = [lx ly lz] and orientation l_a = [lphi ltheta lpsi] (ZYX roll-pitch-yaw) in the world.

Prediction, eq. (2), over a period t with Rot = Rot(phi_k, theta_k, psi_k) from the AHRS and white
acceleration noise n = [n_u n_v n_w] (body frame)::

    p_k = p_{k-1} + Rot (v_{k-1} t + n t^2 / 2)
    v_k = v_{k-1} + n t
    l_k = l_{k-1}                                       (the panel is static)

so, with G the Jacobian of f with respect to n and Sigma_n = diag(sigma_n^2)::

    F = [[I  Rot t  0]        G = [[Rot t^2/2]        Q = G Sigma_n G^T
         [0  I      0]             [I t      ]
         [0  0      I]]            [0        ]]

Updates, eq. (3), z = h(x) + s::

    DVL       z = [u v w]            H = [0 I 0 0]
    depth     z = [z]                H = [0 0 1 0 ...]
    GPS       z = [x y]              H = [I2 0 ...]
    landmark  z = [Rot^T (l_p - p)   H = [[-Rot^T  0  Rot^T  0]       eq. (4)
                   l_a           ]        [ 0      0  0      I]]

The landmark measurement is the panel position in the body frame and the panel orientation in the world;
:func:`landmark_observation` turns a detection ``T_body_panel`` and the AHRS attitude into it.

What this filter adds to the paper, all of it standard EKF practice:

- **AHRS noise.** The paper takes Rot as exact. Here the AHRS noise (``ahrs_std_rad``; zero gives the
  paper's filter) is propagated into Q through dp/d(rpy) and into the landmark update's R through the
  derivatives of ``Rot^T (l_p - p)`` and of the measured world orientation with respect to the attitude.
  With ``T_world_body`` perturbed on the left by a small world rotation w = W(rpy) d(rpy)::

      d(Rot^T a)/d(rpy) = Rot^T [a]x W(rpy)          d(l_a)/d(rpy) = W(l_a)^-1 W(rpy)

- **Landmark initialisation.** The landmark starts unmapped. Its first detection maps it:
  ``l_p = p + Rot z_p``, ``l_a = z_a``, with covariance ``Gx P Gx^T + Gz R Gz^T + Ga Sigma_a Ga^T`` and
  cross-covariance ``Gx P`` with the vehicle, so the vehicle's uncertainty at that moment is in the map.
- **Time.** Measurements carry timestamps; the filter predicts to each one's time. One older than the
  state is dropped (``dropped_stale``), except a delayed DVL reading (below).
- **Delayed DVL readings.** A DVL's velocity is averaged over its ping and arrives about half a ping cycle
  late; its stamp is its arrival. The reading measured the velocity ``dvl_latency_s`` (``ekf.yaml``) before
  its stamp, and is fused at that time: the filter keeps a journal of the calls of the last
  ``2 dvl_latency_s`` (their times, the whole filter state before each, their arguments), restores the
  state before the first call later than the reading's time, applies the reading there and applies the
  later calls again in their order (``refiltered``). The result is exactly the filter that had received the
  reading in time (the test suite checks it step by step); fusing it as if it measured the state at its
  arrival instead makes the velocity lag by the latency while the panel detections do not, and the homing
  limit-cycles (docs/stub.md). This is the plain "state history and re-propagation" way of handling an
  out-of-sequence measurement; with a 0.1 s latency it re-runs two or three AHRS predictions and at most a
  depth and a panel update per DVL reading. With ``dvl_latency_s`` 0 no journal is kept.
- **Outliers.** Every update is gated on its Mahalanobis distance ``d^2 = y^T S^-1 y`` against the
  chi-square quantile of ``gate_probability`` (``rejected_outliers``). The landmark's first detection
  cannot be gated (there is nothing to compare it with). After ``remap_after_rejections`` panel detections
  in a row were rejected, the panel is mapped again from the current one (``remaps``): the map was made
  during a navigation transient, or the panel moved. DVL, depth and GPS readings are applied anyway
  after ``relock_after_rejections`` rejections in a row (``forced_updates``), so a real jump (a collision
  with the panel) cannot lock the filter out; landmark detections never are: a wrong detection must not
  corrupt the map, and a panel that really moved shows as ``landmark_rejections_in_a_row`` growing, for
  the filter maps it again itself after ``remap_after_rejections`` of them.
- **A rejected DVL streak that was real.** When a DVL reading is forced through the gate, the readings
  rejected just before it were not spikes: they agreed with each other and with it, and the vehicle's
  velocity really changed. The probes hitting the seats stop a vehicle doing 0.35 m/s within a tenth of a
  second; the constant-velocity model cannot follow, the three readings at zero are gated out, and the
  estimate coasts on at the old speed for those 0.6 s, ending 13 cm deeper than the seats in every docking
  (measured on the bundled dock mission, seeds 300-309, before this). So the filter keeps the state
  before the first rejected reading of a streak and the calls since (at most ``_MAX_STREAK_CALLS``) in
  its journal (below; without a latency the journal holds only an open streak), and when the streak ends
  in a forced reading it restores that state and applies the calls again with the streak's DVL readings
  through the gate (``refiltered_streaks``): the result is exactly the filter that had accepted them (the
  test suite checks it). A streak can also end in a reading the gate accepts,
  the covariance having grown while the readings were rejected: if that reading agrees with the streak's
  last one (their difference within the gate, for the velocity change the model allows between them),
  the velocity really changed and the streak is taken back the same way; if not, the rejected readings
  were spikes and are forgotten. A reading after ``relock_after_rejections`` rejections counts as forced only
  if the gate would have rejected it: one inside the gate ends the streak as an accepted one does (three
  spikes, then a reading like those before them, stay rejected). With a latency the journal is not
  trimmed past the streak's first reading while the streak is open, and the take-back re-applies the
  journalled calls from there; the result is the filter that had received the streak's readings in time
  and accepted them (the test suite checks both).
- **Navigation transients.** A depth or GPS update forced through the gate means the vehicle's position
  estimate was wrong by more than its covariance allowed (a depth sensor that read a spike and came back,
  a GPS fix after a long dive). The panel was mapped from that estimate, so it is moved with the vehicle
  by the same correction (``map_shifts``): the camera's geometry, the panel relative to the vehicle, is
  kept. The correlations the EKF would have carried it with had faded while the sensor that jumped was
  trusted. From then until a detection agrees with the map (``map_in_doubt``),
  ``remap_after_transient_rejections`` rejected detections in a row are enough to map the panel again.
- **Angles** are wrapped in residuals and in the state.

Two implementations of the same equations are selectable, by ``implementation`` in ``ekf.yaml``
(``filterpy`` or ``kernels``) or, overriding it, by the constructor's ``structured``:

- ``structured=False`` (``implementation: filterpy``) runs filterpy's
  :class:`~filterpy.kalman.ExtendedKalmanFilter` ``predict()`` and ``update()`` with the dense F, Q and H
  above (Joseph-form covariance update). It is the reference.
- ``structured=True`` (``implementation: kernels``, the default) computes the same thing in compiled
  kernels (numba, :mod:`estimators.ekf_kernels`) that use the structure of F and H instead of multiplying
  by them: the
  prediction changes only the position rows and columns of P; DVL, depth and GPS take blocks of P; the
  landmark's H is applied as its blocks. Every update goes through the Cholesky factor of S (``d^2``,
  ``K y`` and ``K S K^T`` from ``L^-1 [H P, y]``), the optimal-gain form of the covariance update (equal
  to the Joseph form for the Kalman gain). Each kernel writes the upper triangle of P and mirrors it, so
  P stays exactly symmetric; every ``pd_check_interval`` steps P is still tested by Cholesky and, if it
  has lost positive definiteness, its eigenvalues are floored at ``min_eigenvalue``
  (``covariance_repairs``). The tests check both paths agree step by step, gate decisions included.

Example::

    ekf = EkfSlam(load_ekf_config(), initial_position_m=[0, 0, 2], initial_position_std_m=0.5, t0_s=0.0)
    ekf.update_dvl(dvl_reading, rpy_rad=ahrs.rpy_rad)
    ekf.update_landmark(t_s, landmark_observation(T_body_panel, ahrs.rpy_rad), None, ahrs.rpy_rad)
    nav = ekf.estimate(ahrs.rpy_rad, ahrs.angular_velocity_radps)

Simplifications: one landmark; the landmark orientation is three Euler angles (fine for an upright panel,
singular at pitch +-90 deg); velocity is modelled in the body frame as constant between predictions while
the orientation is held at the AHRS value given for each prediction step (as the paper does).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from numpy.typing import ArrayLike
from scipy.stats import chi2

from iauv.estimators import ekf_kernels as kernels
from iauv.estimators.config import EkfConfig
from iauv.geometry import Array, R_to_rpy, rpy_to_R, wrap_angle
from iauv.vehicles.hal import (
    DepthReading,
    DvlReading,
    GpsReading,
    LandmarkEstimate,
    NavigationEstimate,
)

DIM_X = 12
# Blocks of the state vector, eq. (1).
POS = slice(0, 3)      # x y z (world)
VEL = slice(3, 6)      # u v w (body)
LPOS = slice(6, 9)     # lx ly lz (world)
LRPY = slice(9, 12)    # lphi ltheta lpsi (world)

STALE_TOLERANCE_S = 1e-9
_LARGEST_FINITE = float(np.finfo(float).max)
#: The calls kept for a rejected DVL streak's re-filtering: a streak ends at the fourth DVL reading (0.8 s
#: at 5 Hz, with relock_after_rejections 3) and holds a few tens of calls; one that goes on past this (the
#: DVL silent after a rejection) is forgotten.
_MAX_STREAK_CALLS = 400

_I3 = np.eye(3)
_ZERO6 = np.zeros((6, 6))


def _selection(rows: list[int]) -> Array:
    H = np.zeros((len(rows), DIM_X))
    H[np.arange(len(rows)), rows] = 1.0
    return H


H_DVL = _selection([3, 4, 5])       # [u v w]
H_DEPTH = _selection([2])           # [z]
H_GPS = _selection([0, 1])          # [x y]


def skew(a: ArrayLike) -> Array:
    """[a]x, the cross-product matrix: skew(a) @ b == cross(a, b)."""
    a0, a1, a2 = a if isinstance(a, list) else np.asarray(a, dtype=float).reshape(3).tolist()
    return np.array([[0.0, -a2, a1], [a2, 0.0, -a0], [-a1, a0, 0.0]])


def rpy_rates_to_world(rpy_rad: ArrayLike) -> Array:
    """W(rpy): the world-frame angular velocity produced by ZYX Euler-angle rates, w = W @ d(rpy)/dt.

    Equivalently, ``rpy_to_R(rpy + d) ~ (I + [W d]x) rpy_to_R(rpy)`` for a small d.
    """
    _, pitch, yaw = np.asarray(rpy_rad, dtype=float).reshape(3).tolist()
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


def world_to_rpy_rates(rpy_rad: ArrayLike) -> Array:
    """W(rpy)^-1 in closed form (singular at pitch +-90 deg)."""
    _, pitch, yaw = np.asarray(rpy_rad, dtype=float).reshape(3).tolist()
    cp, tp = math.cos(pitch), math.tan(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy / cp, sy / cp, 0.0], [-sy, cy, 0.0], [cy * tp, sy * tp, 1.0]])


def _R_and_W(rpy_rad: ArrayLike) -> tuple[Array, Array, tuple[float, ...]]:
    """rpy_to_R, rpy_rates_to_world and (cos, sin) of roll, pitch, yaw, sharing their trigonometry (this
    runs on every prediction)."""
    roll, pitch, yaw = rpy_rad if isinstance(rpy_rad, list) else np.asarray(rpy_rad, dtype=float).tolist()
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    RW = np.array([
        cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
        sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
        -sp, cp * sr, cp * cr,
        cy * cp, -sy, 0.0,
        sy * cp, cy, 0.0,
        -sp, 0.0, 1.0,
    ]).reshape(2, 3, 3)
    return RW[0], RW[1], (cr, sr, cp, sp, cy, sy)


def _angles(rpy_rad: ArrayLike) -> tuple[float, float, float]:
    """Roll, pitch, yaw as Python floats for the kernels (whatever the caller's sequence holds, so that
    integer angles do not make numba compile another version)."""
    if type(rpy_rad) is np.ndarray:
        roll, pitch, yaw = rpy_rad.tolist()       # one call for the three (the usual case, AHRS arrays)
    else:
        roll, pitch, yaw = rpy_rad
    return float(roll), float(pitch), float(yaw)


def _wrap(a: Array) -> Array:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def landmark_observation(T_body_panel: ArrayLike, rpy_vehicle_rad: ArrayLike) -> Array:
    """The paper's landmark measurement (eqs. 3-4) from a panel detection.

    ``T_body_panel`` is the panel pose in the body frame (``T_body_camera @ T_camera_panel``); the result
    is ``z = [Rot^T (l_p - p), l_a]`` (6,): the panel position in the body frame and the panel orientation
    in the world, ``rpy(Rot(rpy_vehicle) @ R_body_panel)``, with Rot from the AHRS.
    """
    T = np.asarray(T_body_panel, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_body_panel must be 4 x 4, got {T.shape}")
    z = np.empty(6)
    z[0:3] = T[:3, 3]
    z[3:6] = R_to_rpy(rpy_to_R(rpy_vehicle_rad) @ T[:3, :3])
    return z


def landmark_observation_noise(T_body_camera: ArrayLike, T_camera_panel: ArrayLike,
                               covariance: ArrayLike, rpy_vehicle_rad: ArrayLike) -> Array:
    """R (6 x 6) for :meth:`EkfSlam.update_landmark` from a detection's own covariance.

    ``covariance`` is on ``[x y z rx ry rz]`` of ``T_camera_panel`` as the detectors report it
    (:class:`vehicles.hal.Detection`): the position in the camera frame and a small rotation vector about
    the camera axes, ``R = exp([r]x) R_hat``. The result is on the measurement of
    :func:`landmark_observation`, ``R = J covariance J^T`` with ``J = diag(R_body_camera,
    W(z_a)^-1 Rot R_body_camera)``: ``R_world_panel = Rot R_bc exp([r]x) R_cp = exp([Rot R_bc r]x)
    R_world_panel``, a world rotation vector ``Rot R_bc r`` that moves the roll-pitch-yaw ``z_a`` by
    ``W(z_a)^-1 Rot R_bc r`` (first order). The AHRS part is not in it; the filter adds that.
    """
    T_bc = np.asarray(T_body_camera, dtype=float)
    T_cp = np.asarray(T_camera_panel, dtype=float)
    C = np.asarray(covariance, dtype=float)
    if T_bc.shape != (4, 4) or T_cp.shape != (4, 4) or C.shape != (6, 6):
        raise ValueError("expected two 4 x 4 transforms and a 6 x 6 covariance")
    R = landmark_measurement(T_bc, T_cp, C, rpy_vehicle_rad)[1]
    assert R is not None
    return R


def landmark_measurement(T_body_camera: Array, T_camera_panel: Array, covariance: Array | None,
                         rpy_vehicle_rad: ArrayLike) -> tuple[Array, Array | None]:
    """The landmark measurement ``z`` of :func:`landmark_observation` (for ``T_body_camera @
    T_camera_panel``) and its noise R (:func:`landmark_observation_noise`, which documents it) of one
    detection, sharing the rotation ``Rot R_body_camera R_camera_panel`` and its roll-pitch-yaw (the stub
    vehicle's path for every panel detection, by the compiled kernel
    :func:`estimators.ekf_kernels.landmark_measurement`). ``covariance`` None gives R None (the filter's
    default)."""
    roll, pitch, yaw = _angles(rpy_vehicle_rad)
    C = _ZERO6 if covariance is None else np.asarray(covariance, dtype=float)
    z, R = kernels.landmark_measurement(np.asarray(T_body_camera, dtype=float),
                                        np.asarray(T_camera_panel, dtype=float), C, roll, pitch, yaw)
    return z, (None if covariance is None else R)


def _column(z: ArrayLike, m: int, what: str) -> Array:
    """z as an (m, 1) column. filterpy's update() needs a column: a flat z broadcasts silently against
    the (m, 1) prediction into an (m, m) residual and a wrongly shaped state, so the shape is fixed here."""
    z = np.asarray(z, dtype=float)
    if z.size != m or z.ndim > 2 or (z.ndim == 2 and 1 not in z.shape):
        raise ValueError(f"{what}: expected {m} values, got an array of shape {z.shape}")
    return z.reshape(m, 1)   # a non-finite z gives a NaN Mahalanobis distance, which the gate rejects


class EkfSlam(ExtendedKalmanFilter):
    """The paper's 12-state EKF-SLAM (sec. III, eqs. 1-4) on filterpy's ExtendedKalmanFilter.

    ``x`` is the (12, 1) state column of eq. (1) and ``P`` its 12 x 12 covariance; ``t_s`` the time they
    refer to. Each ``update_*`` predicts to the measurement's time first and returns True if the
    measurement was applied (False if stale or rejected by the gate). After an update ``y`` and ``S`` hold
    its residual and innovation covariance; filterpy's ``K`` is kept by the reference path only.

    Counters: ``dropped_stale``, ``rejected_outliers``, ``forced_updates``, ``covariance_repairs``,
    ``refiltered`` (delayed DVL readings fused at their time), ``refiltered_streaks`` (rejected DVL streaks
    taken back when they ended in a forced reading; their readings are then not counted as rejected);
    ``last_mahalanobis_sq`` is the d^2 of the last gated measurement.
    """

    def __init__(self, config: EkfConfig, initial_position_m: ArrayLike, initial_position_std_m: ArrayLike,
                 t0_s: float, *, structured: bool | None = None) -> None:
        super().__init__(dim_x=DIM_X, dim_z=6)
        self.config = config
        self.structured = config.implementation == "kernels" if structured is None else bool(structured)
        self.t_s = float(t0_s)
        position = np.asarray(initial_position_m, dtype=float).reshape(3)
        std_p = np.broadcast_to(np.asarray(initial_position_std_m, dtype=float), (3,))
        self.x = np.zeros((DIM_X, 1))
        self.x[POS, 0] = position
        self.P = np.eye(DIM_X)   # landmark block: placeholder until mapped, uncorrelated with the vehicle
        self.P[POS, POS] = np.diag(std_p**2)
        self.P[VEL, VEL] = np.eye(3) * config.initial_velocity_std_mps**2
        self._sigma_n2 = np.asarray(config.acceleration_noise_std_mps2, dtype=float) ** 2   # Sigma_n
        self._sigma_a2 = np.asarray(config.ahrs_std_rad, dtype=float) ** 2                  # Sigma_a
        self._ahrs_noise = bool(np.any(self._sigma_a2 > 0.0))
        self.R_landmark = np.diag(np.concatenate([config.landmark_position_std_m,
                                                  config.landmark_rpy_std_rad]) ** 2)
        self._gate = {m: float(chi2.ppf(config.gate_probability, m)) for m in (1, 2, 3, 6)}
        self._mapped = False
        self.dropped_stale = 0
        self.rejected_outliers = 0
        self.remaps = 0                      # times the panel was mapped again (remap_after_rejections)
        self._map_in_doubt = False           # a position update forced through the gate since the map agreed
        self.map_shifts = 0                  # forced position updates that moved the mapped panel along
        self.forced_updates = 0
        self._rejections_in_a_row = {1: 0, 2: 0, 3: 0, 6: 0}
        self.covariance_repairs = 0
        self.last_mahalanobis_sq = float("nan")
        self._steps_since_check = 0
        self._last_rpy: ArrayLike = np.zeros(3)   # attitude for depth/GPS predictions (no AHRS input)
        self._rw_key: list[float] | None = None    # cache of (Rot, W) for the last attitude seen
        self._rw: tuple[Array, Array, tuple[float, ...]] = (_I3, _I3, ())
        self._sigma_na2 = np.concatenate([self._sigma_n2, self._sigma_a2])   # diag(Sigma_n, Sigma_a)
        self._R_dvl_std = -1.0                     # cache of the DVL R for the last std seen
        self._R_dvl = _I3
        self._dvl_latency_s = float(config.dvl_latency_s)
        # Delayed readings: the calls of the last history_s, each with the state before it.
        self._history_s = 2.0 * self._dvl_latency_s
        self._journal: list[tuple[float, dict, str, tuple]] = []
        self.refiltered = 0                  # delayed readings fused at their time by re-filtering
        # A DVL streak rejected by the gate (see "A rejected DVL streak that was real"): the journal entry
        # of its first reading (the state before it); the journal keeps every call since while it is open.
        self._streak: tuple[float, dict, str, tuple] | None = None
        self._streak_last: tuple[float, Array] = (0.0, np.zeros((3, 1)))   # its last reading (t_m, z)
        self._force_dvl = False
        self.refiltered_streaks = 0

    def _rot(self, rpy_rad: ArrayLike) -> tuple[Array, Array, tuple[float, ...]]:
        """(Rot, W, trig) of an attitude, cached: one AHRS reading usually serves a prediction and an
        update."""
        key = rpy_rad.tolist() if isinstance(rpy_rad, np.ndarray) else [float(v) for v in rpy_rad]
        if key != self._rw_key:
            self._rw = _R_and_W(key)
            self._rw_key = key
        return self._rw

    # -----------------------------------------------------------------------------------------------------
    # Prediction, eq. (2)

    def transition(self, dt_s: float, rpy_rad: ArrayLike) -> tuple[Array, Array]:
        """Dense F and Q of eq. (2) for a period ``dt_s`` with the AHRS attitude ``rpy_rad``."""
        Rot, W, _ = self._rot(rpy_rad)
        t = float(dt_s)
        F = np.eye(DIM_X)
        F[POS, VEL] = Rot * t
        G = np.zeros((DIM_X, 3))           # d f / d n
        G[POS] = Rot * (t * t / 2.0)
        G[VEL] = _I3 * t
        Q = G @ np.diag(self._sigma_n2) @ G.T
        if self._ahrs_noise:               # not in the paper: AHRS noise through Rot, Ja = d f_p / d rpy
            Ja = -skew(Rot @ self.x[VEL, 0] * t) @ W
            Q[POS, POS] += Ja @ np.diag(self._sigma_a2) @ Ja.T
        return F, Q

    def predict_to(self, t_s: float, rpy_rad: ArrayLike) -> None:
        """Predict the state to time ``t_s`` (eq. 2) with the AHRS attitude as control; no-op if not later."""
        self._log(t_s, "predict_to", (t_s, rpy_rad))
        self._predict_to(t_s, rpy_rad)

    def _predict_to(self, t_s: float, rpy_rad: ArrayLike) -> None:
        self._last_rpy = rpy_rad
        dt = float(t_s) - self.t_s
        if dt <= 0.0:
            return
        if self.structured:
            self._predict_structured(dt, rpy_rad)
        else:
            self.F, self.Q = self.transition(dt, rpy_rad)
            ExtendedKalmanFilter.predict(self)
        self.t_s = float(t_s)

    def _predict_structured(self, t: float, rpy_rad: ArrayLike) -> None:
        """x = F x, P = F P F^T + Q with F and Q of eq. (2), by the compiled kernel
        (:func:`estimators.ekf_kernels.predict`).

        Q is nonzero only on the vehicle block: Q[0:6, 0:6] = G diag(Sigma_n, Sigma_a) G^T with
        G = [[Rot t^2/2, Ja], [I t, 0]] and Ja = d p_k / d rpy = -[Rot v t]x W (zero if the AHRS is exact).
        """
        roll, pitch, yaw = _angles(rpy_rad)
        kernels.predict(self.P, self.x, roll, pitch, yaw, t, self._sigma_na2, self._ahrs_noise)
        self._count_step()

    # -----------------------------------------------------------------------------------------------------
    # Updates, eqs. (3)-(4)

    def _admit(self, t_s: float) -> bool:
        if t_s < self.t_s - STALE_TOLERANCE_S:
            self.dropped_stale += 1
            return False
        return True

    def update_dvl(self, reading: DvlReading, rpy_rad: ArrayLike) -> bool:
        """DVL body velocity [u v w]: H = [0 I 0 0], fused at the time it measured, ``dvl_latency_s``
        before its stamp (see "Delayed DVL readings" in the module docstring)."""
        z = _column(reading.velocity_mps, 3, "DVL velocity")
        if reading.std_mps != self._R_dvl_std:
            self._R_dvl_std = reading.std_mps
            self._R_dvl = _I3 * (reading.std_mps * reading.std_mps)
        R = self._R_dvl
        t_m = float(reading.t_s) - self._dvl_latency_s
        rejections_before = self._rejections_in_a_row[3]   # no DVL call lies between t_m and now: in order
        dropped = self.dropped_stale
        forced = False                  # whether this reading's own update was forced through the gate

        def apply(late: bool) -> bool:
            nonlocal forced
            before = self.forced_updates
            applied = self._velocity_update(t_m, z, R, self._last_rpy if late else rpy_rad)
            forced = self.forced_updates > before
            return applied

        applied, entry = self._at_time(t_m, "update_dvl", (reading, rpy_rad), apply)
        if self._force_dvl or self.dropped_stale != dropped:    # (a streak's re-filter, or stale)
            return applied
        if self._streak is None:
            if not applied and rejections_before == 0:      # rejected: a streak opens at this reading
                if entry is None:
                    # Not journalled (no latency): a rejected update changes nothing but the gate's
                    # counters, so the state now is the one predicted to the reading's time (applying the
                    # reading again from it predicts nothing); with the rejection uncounted, it is the
                    # state before the reading.
                    before = self._snapshot()
                    before["rejected_outliers"] -= 1
                    before["_rejections_in_a_row"][3] = 0
                    entry = (t_m, before, "update_dvl", (reading, rpy_rad))
                    self._journal.append(entry)
                self._streak = entry
                self._streak_last = (t_m, z)
        elif applied:
            # Forced, or let in by the gate and agreeing with the streak: the streak was real. Let in and
            # disagreeing (after the relock count too, when the gate is open but this reading was inside
            # it anyway): the rejected ones were spikes.
            if forced or self._agrees_with_the_streak(t_m, z, R):
                self._refilter_streak()
            else:
                self._streak = None             # the rejected ones were spikes
        else:
            self._streak_last = (t_m, z)
        return applied

    def _agrees_with_the_streak(self, t_m: float, z: Array, R: Array) -> bool:
        """Whether a DVL reading the gate accepted after a rejected streak agrees with the streak's last
        reading: their difference within the same gate, for the velocity change the model allows between
        them (``acceleration_noise_std_mps2`` over the time between) and both readings' noise. Then the
        velocity really changed, and the filter's covariance, grown while the readings were rejected, let
        this one in; the streak is taken back as a forced one would be. Otherwise the rejected readings
        were spikes."""
        t_r, z_r = self._streak_last
        dt = t_m - t_r
        variance = self._sigma_n2 * (dt * dt) + 2.0 * np.diag(R)
        d = (z - z_r).ravel()
        return float(np.sum(d * d / variance)) <= self._gate[3]

    def _refilter_streak(self) -> None:
        """The streak of rejected DVL readings was real: back to the state before its first reading (its
        journal entry), and every journalled call since applied again with the streak's readings through
        the gate."""
        entry = self._streak
        self._streak = None
        journal = self._journal
        i = next(k for k in range(len(journal) - 1, -1, -1) if journal[k] is entry)
        later = journal[i:]
        del journal[i:]
        refiltered = self.refiltered
        self.__dict__.update(entry[1])
        self._force_dvl = True
        try:
            for _, _, name, args in later:
                getattr(self, name)(*args)
        finally:
            self._force_dvl = False
        self.refiltered = refiltered
        self.refiltered_streaks += 1

    def update_position_anchor(self, t_s: float, position_m: ArrayLike, std_m: float) -> bool:
        """A position pseudo-measurement at ``t_s``: z = ``position_m`` on [x y z], H = [I 0 ...] (eq. 3),
        R = ``std_m``^2 I, for a vehicle its software knows to be held where it was (the docked navigation
        mode of :mod:`iauv.stack.navigation`). Not gated: it is the vehicle's own knowledge, not a sensor
        that can spike; predicted with the last attitude given."""
        z = _column(position_m, 3, "position anchor")
        self._log(t_s, "update_position_anchor", (t_s, position_m, std_m))
        if not self._admit(t_s):
            return False
        self._predict_to(t_s, self._last_rpy)
        R = _I3 * (float(std_m) ** 2)
        if self.structured:
            status, _, y, S = kernels.update_block(self.P, self.x, 0, z, R, _LARGEST_FINITE)
            if status == kernels.NOT_POSITIVE_DEFINITE:
                raise np.linalg.LinAlgError("innovation covariance is not positive definite")
            self.y, self.S = y, S
            self._count_step()
            return True
        H = _selection([0, 1, 2])
        h = H @ self.x
        ExtendedKalmanFilter.update(self, z, HJacobian=lambda _x: H, Hx=lambda _x: h, R=R)
        return True

    def _velocity_update(self, t_s: float, z: Array, R: Array, rpy_rad: ArrayLike) -> bool:
        if not self._admit(t_s):
            return False
        self._predict_to(t_s, rpy_rad)
        return self._update(z, H_DVL, R, cols=VEL)

    # -----------------------------------------------------------------------------------------------------
    # Delayed readings: the journal of the last history_s and re-filtering from a reading's time

    def _log(self, t_s: float, method: str, args: tuple) -> tuple | None:
        """Journal a call (its time, the filter's state before it, how to call it again) while delayed
        readings are expected (``dvl_latency_s`` > 0) or a rejected DVL streak is open; entries older than
        the history, or than the open streak's first reading, are dropped."""
        journal = self._journal
        streak = self._streak
        if self._history_s <= 0.0 and streak is None:
            if journal:
                journal.clear()                 # (a streak just closed: nothing to keep without a latency)
            return None
        entry = (float(t_s), self._snapshot(), method, args)
        journal.append(entry)
        horizon_s = float(t_s) - self._history_s
        if streak is not None:                  # kept back to the open streak's first reading
            if len(journal) > _MAX_STREAK_CALLS:
                self._streak = None             # (the DVL went quiet after a rejection: nothing to redo)
            else:
                horizon_s = min(horizon_s, streak[0])
        if journal[0][0] < horizon_s:
            keep = 0
            while keep < len(journal) and journal[keep][0] < horizon_s:
                keep += 1
            del journal[:keep]
        return entry

    def _snapshot(self) -> dict:
        """The filter's whole state: every attribute, with the ones updated in place copied."""
        state = self.__dict__.copy()
        del state["_journal"]
        del state["_streak"]
        del state["_streak_last"]
        del state["_force_dvl"]        # (a re-filter's mode, not the filter's state)
        state["x"] = self.x.copy()
        state["P"] = self.P.copy()
        state["_rejections_in_a_row"] = dict(self._rejections_in_a_row)
        return state

    def _at_time(self, t_m: float, method: str, args: tuple,
                 apply: Callable[[bool], bool]) -> tuple[bool, tuple | None]:
        """Apply a reading that measured the state at ``t_m``. At or after the filter's time: as usual
        (``apply(False)``). Before it, within the journal: the state before the first journalled call later
        than ``t_m`` is restored, the reading applied at ``t_m`` (``apply(True)``: predicted there with the
        attitude the filter had then, not the caller's newer one), and the later calls applied again in
        their order, so the result is the filter that had received the reading in time. Older than the
        journal: dropped as stale (``dropped_stale``). Returns whether it was applied, and its journal
        entry (None if stale)."""
        if t_m >= self.t_s - STALE_TOLERANCE_S or self._history_s <= 0.0:
            entry = self._log(t_m, method, args)
            return apply(False), entry
        journal = self._journal
        i = len(journal)
        while i > 0 and journal[i - 1][0] > t_m:
            i -= 1
        if i == len(journal) or journal[i][1]["t_s"] > t_m + STALE_TOLERANCE_S:
            self.dropped_stale += 1
            return False, None
        later = journal[i:]
        state = journal[i][1]
        del journal[i:]
        self.__dict__.update(state)
        # Journalled with the attitude it is predicted with, so that applying it again gives the same.
        entry = (t_m, self._snapshot(), method, (*args[:-1], self._last_rpy))
        self._journal.append(entry)
        applied = apply(True)
        self.refiltered += 1
        for _, _, name, call_args in later:
            getattr(self, name)(*call_args)
        return applied, entry

    def update_depth(self, reading: DepthReading) -> bool:
        """Pressure depth [z]: H = [0 0 1 0 ...]. Predicted with the last attitude given (no AHRS here)."""
        z = _column(reading.depth_m, 1, "depth")
        self._log(reading.t_s, "update_depth", (reading,))
        if not self._admit(reading.t_s):
            return False
        self._predict_to(reading.t_s, self._last_rpy)
        R = np.array([[float(reading.std_m) ** 2]])
        return self._position_update(z, H_DEPTH, R, slice(2, 3))

    def update_gps(self, reading: GpsReading) -> bool:
        """GPS north-east [x y]: H = [I2 0 ...] (only at the surface). Predicted with the last attitude."""
        z = _column(reading.north_east_m, 2, "GPS position")
        self._log(reading.t_s, "update_gps", (reading,))
        if not self._admit(reading.t_s):
            return False
        self._predict_to(reading.t_s, self._last_rpy)
        R = np.eye(2) * float(reading.std_m) ** 2
        return self._position_update(z, H_GPS, R, slice(0, 2))

    def _position_update(self, z: Array, H: Array, R: Array, cols: slice) -> bool:
        """A depth or GPS update. When it is forced through the gate (``relock_after_rejections``) with the
        panel mapped, it is a navigation transient: the vehicle's position estimate was wrong by the
        correction, and so was the mapped panel, which was placed by that estimate plus what the camera
        saw. The panel is moved with the vehicle (its position relative to the vehicle, the camera's
        geometry, is kept; the covariance is the update's) and the map is in doubt until a detection
        agrees with it (``remap_after_transient_rejections``)."""
        m = z.shape[0]
        if not self._mapped or self._rejections_in_a_row[m] < self.config.relock_after_rejections:
            return self._update(z, H, R, cols=cols)     # cannot be forced: the usual gated update
        forced_before = self.forced_updates
        p_before, l_before = self.x[POS, 0].copy(), self.x[LPOS, 0].copy()
        applied = self._update(z, H, R, cols=cols)
        if self.forced_updates != forced_before:
            self.x[LPOS, 0] = l_before + (self.x[POS, 0] - p_before)
            self._map_in_doubt = True
            self.map_shifts += 1
        return applied

    @property
    def mapped(self) -> bool:
        """True once the panel has been initialised in the state from a detection."""
        return self._mapped

    def landmark_jacobian(self, rpy_rad: ArrayLike) -> Array:
        """H of eq. (4) (6 x 12), dense, for the attitude ``rpy_rad``."""
        RotT = rpy_to_R(rpy_rad).T
        H = np.zeros((6, DIM_X))
        H[0:3, POS] = -RotT
        H[0:3, LPOS] = RotT
        H[3:6, LRPY] = _I3
        return H

    def landmark_prediction(self, rpy_rad: ArrayLike) -> Array:
        """h(x) = [Rot^T (l_p - p); l_a] (6, 1), the expected landmark measurement, eqs. (3)-(4)."""
        h = np.empty((6, 1))
        h[0:3] = rpy_to_R(rpy_rad).T @ (self.x[LPOS] - self.x[POS])
        h[3:6] = self.x[LRPY]
        return h

    def landmark_noise(self, z: ArrayLike, rpy_rad: ArrayLike, R: ArrayLike | None = None,
                       h_p: ArrayLike | None = None) -> Array:
        """R of a landmark measurement: the detection noise plus the AHRS noise mapped through the
        measurement's dependence on the attitude (rows: position in body, orientation in world),
        ``R + Ja Sigma_a Ja^T`` with ``Ja = [-d(Rot^T a)/d rpy; d z_a/d rpy]`` and ``a = l_p - p``:

        - ``d(Rot^T a)/d rpy = Rot^T [a]x W = [h_p]x E`` with ``h_p = Rot^T a`` the predicted position
          (passed as ``h_p`` by a caller that has it) and ``E = Rot^T W`` the body-frame Euler-rate matrix
          ``[[1, 0, -sp], [0, cr, sr cp], [0, -sr, cr cp]]``;
        - ``d z_a/d rpy = W(z_a)^-1 W(rpy)`` (``z_a = rpy(Rot R_body_panel)``).

        Written out in scalars: this runs on every detection.
        """
        R = self.R_landmark if R is None else np.asarray(R, dtype=float)
        if not self._ahrs_noise:
            return R
        Rot, _, (cr, sr, cp, sp, cy, sy) = self._rot(rpy_rad)
        if h_p is None:
            h_p = Rot.T @ (self.x[LPOS, 0] - self.x[POS, 0])
        h0, h1, h2 = h_p if isinstance(h_p, list) else np.asarray(h_p, dtype=float).reshape(3).tolist()
        _, _, _, _, za_pitch, za_yaw = np.asarray(z, dtype=float).ravel().tolist()
        # -[h]x E, rows of -[h]x = (0, h2, -h1), (-h2, 0, h0), (h1, -h0, 0).
        e11, e12, e21, e22 = cr, sr * cp, -sr, cr * cp   # E = [[1, 0, -sp], [0, e11, e12], [0, e21, e22]]
        # W(z_a)^-1 W(rpy), with W(rpy) = [[cy cp, -sy, 0], [sy cp, cy, 0], [-sp, 0, 1]].
        cl, tl = math.cos(za_pitch), math.tan(za_pitch)
        ca, sa = math.cos(za_yaw), math.sin(za_yaw)
        u0, u1 = ca * cy * cp + sa * sy * cp, -ca * sy + sa * cy     # (ca, sa, 0) . columns of W
        Ja = np.array([
            0.0, h2 * e11 - h1 * e21, h2 * e12 - h1 * e22,
            -h2, h0 * e21, h2 * sp + h0 * e22,
            h1, -h0 * e11, -h1 * sp - h0 * e12,
            u0 / cl, u1 / cl, 0.0,
            -sa * cy * cp + ca * sy * cp, sa * sy + ca * cy, 0.0,
            tl * u0 - sp, tl * u1, 1.0,
        ]).reshape(6, 3)
        return R + (Ja * self._sigma_a2) @ Ja.T

    def update_landmark(self, t_s: float, z: ArrayLike, R: ArrayLike | None, rpy_rad: ArrayLike) -> bool:
        """Panel detection ``z`` (from :func:`landmark_observation`), eqs. (3)-(4).

        ``R`` (6 x 6) is the detection's noise on ``[position in body, orientation in world]`` without the
        AHRS contribution (added here); None uses the configured default. The first detection maps the
        panel.
        """
        z = _column(z, 6, "landmark observation")
        if R is not None:
            R = np.asarray(R, dtype=float)
            if R.shape != (6, 6):
                raise ValueError(f"landmark R must be 6 x 6, got {R.shape}")
        self._log(t_s, "update_landmark", (t_s, z, R, rpy_rad))
        if not self._admit(t_s):
            return False
        self._predict_to(t_s, rpy_rad)
        if not self._mapped:
            if not np.isfinite(z).all():
                raise ValueError(f"landmark observation is not finite: {z.ravel()}")
            self._initialise_landmark(z, self.R_landmark if R is None else R, rpy_rad)
            return True
        if not self.structured:
            applied = self._update(z, self.landmark_jacobian(rpy_rad), self.landmark_noise(z, rpy_rad, R),
                                   y=_landmark_residual(z, self.landmark_prediction(rpy_rad)))
        else:
            roll, pitch, yaw = _angles(rpy_rad)
            status, d2, y, S = kernels.update_landmark(
                self.P, self.x, roll, pitch, yaw, z, self.R_landmark if R is None else R, self._sigma_a2,
                self._ahrs_noise, self._threshold(6))
            applied = self._applied(status, d2, y, S)
        if applied:
            self._map_in_doubt = False
        elif self._rejections_in_a_row[6] >= self._remap_after() and np.isfinite(z).all():
            # The map and the detections keep disagreeing: map the panel again from this detection.
            self._forget_landmark()
            self._initialise_landmark(z, self.R_landmark if R is None else R, rpy_rad)
            self.remaps += 1
            return True
        return applied

    def _remap_after(self) -> int:
        """Panel detections rejected in a row that make the panel be mapped again: fewer while the map is in
        doubt (a depth or GPS update was forced through the gate since a detection last agreed with it)."""
        if self._map_in_doubt:
            return self.config.remap_after_transient_rejections
        return self.config.remap_after_rejections

    @property
    def map_in_doubt(self) -> bool:
        """Whether the vehicle's position was forced through the gate since a detection last agreed with the
        map (see ``remap_after_transient_rejections`` in ``ekf.yaml``)."""
        return self._map_in_doubt

    def _initialise_landmark(self, z: Array, R: Array, rpy_rad: ArrayLike) -> None:
        """Map the panel: l_p = p + Rot z_p, l_a = z_a, with the covariance of that function."""
        Rot, W, _ = self._rot(rpy_rad)
        x, P = self.x, self.P
        z_p = z[0:3]
        x[LPOS] = x[POS] + Rot @ z_p
        x[LRPY] = _wrap(z[3:6])
        Gz = np.zeros((6, 6))                               # d l / d z
        Gz[0:3, 0:3] = Rot
        Gz[3:6, 3:6] = _I3
        P_ll = Gz @ R @ Gz.T
        P_ll[0:3, 0:3] += P[POS, POS]                       # Gx P Gx^T, Gx = d l / d x = [[I 0 ...], [0 ...]]
        if self._ahrs_noise:
            Ga = np.empty((6, 3))                           # d l / d rpy
            Ga[0:3] = -skew(Rot @ z_p[:, 0]) @ W
            Ga[3:6] = world_to_rpy_rates(z[3:6, 0]) @ W
            P_ll += (Ga * self._sigma_a2) @ Ga.T
        floor = np.array([self.config.landmark_initial_position_std_floor_m] * 3
                         + [self.config.landmark_initial_rpy_std_floor_rad] * 3) ** 2
        P_ll = 0.5 * (P_ll + P_ll.T)                        # exactly symmetric, as the kernels keep P
        d = np.diag(P_ll)
        P_ll[np.diag_indices(6)] = np.maximum(d, floor)      # raise only: the block stays PD
        P[6:12, :] = 0.0
        P[:, 6:12] = 0.0
        P[LPOS, 0:6] = P[POS, 0:6]                           # Gx P: the landmark inherits p's error
        P[0:6, LPOS] = P[0:6, POS]
        P[6:12, 6:12] = P_ll
        self._mapped = True
        self._map_in_doubt = False

    def _update(self, z: Array, H: Array, R: Array, *, cols: slice | None = None,
                y: Array | None = None) -> bool:
        """One gated EKF update with observation matrix ``H``: of the state block ``cols`` that H selects
        (residual ``z - x[cols]``), or of the landmark with its residual ``y = z - h(x)`` (reference path).

        Structured: the block update kernel (``P H^T`` is a column block of P).
        Reference: filterpy's ``update()`` with the dense H (Joseph form).
        """
        if self.structured:
            assert cols is not None and cols.stop - cols.start == z.shape[0]
            status, d2, y, S = kernels.update_block(self.P, self.x, cols.start, z, R,
                                                    self._threshold(z.shape[0]))
            return self._applied(status, d2, y, S)
        if y is None:
            assert cols is not None
            y = z - self.x[cols]
        PHt = self.P @ H.T
        S = H @ PHt + R
        if not self._gate_accepts(y, S):
            return False
        h = z - y                                           # the prediction, as filterpy wants Hx
        residual: Callable[[Array, Array], Array] = _landmark_residual if z.shape[0] == 6 else np.subtract
        ExtendedKalmanFilter.update(self, z, HJacobian=lambda _x: H, Hx=lambda _x: h, R=R,
                                    residual=residual)
        assert self.x.shape == (DIM_X, 1) and self.P.shape == (DIM_X, DIM_X)
        if z.shape[0] == 6:
            self._wrap_landmark_angles()
        return True

    def _wrap_landmark_angles(self) -> None:
        a = self.x[LRPY, 0].tolist()
        if max(a) >= math.pi or min(a) < -math.pi:
            self.x[LRPY, 0] = [wrap_angle(v) for v in a]

    def _gate_accepts(self, y: Array, S: Array) -> bool:
        return self._passes_gate(y.shape[0], float((y.T @ np.linalg.solve(S, y))[0, 0]))

    def _passes_gate(self, m: int, d2: float) -> bool:
        """The Mahalanobis gate on a measurement of size ``m`` with distance ``d2`` (see
        :meth:`_threshold`); counts the decision."""
        accepted = d2 <= self._threshold(m)
        self._count_gate(m, d2, accepted)
        return accepted

    def _threshold(self, m: int) -> float:
        """The largest d^2 to accept for the next measurement of size ``m``. ``m`` tells the sensors apart:
        1 depth, 2 GPS, 3 DVL, 6 landmark. A DVL, depth or GPS reading is applied anyway, whatever its
        (finite) d^2, after ``relock_after_rejections`` rejections in a row of that sensor: those updates are
        linear in x, so a large innovation is handled exactly, and a real change (a collision, a gust) must
        not lock the filter out for good. Landmark detections are never forced (see
        :meth:`forget_landmark`)."""
        if m != 6 and self._rejections_in_a_row[m] >= self.config.relock_after_rejections:
            return _LARGEST_FINITE          # accepts any finite d^2, never inf or NaN
        if m == 3 and self._force_dvl:      # a rejected DVL streak re-filtered (update_dvl)
            return _LARGEST_FINITE
        return self._gate[m]

    def _count_gate(self, m: int, d2: float, accepted: bool) -> None:
        self.last_mahalanobis_sq = d2
        if not accepted:
            self._rejections_in_a_row[m] += 1
            self.rejected_outliers += 1
            return
        if d2 > self._gate[m]:
            self.forced_updates += 1
        self._rejections_in_a_row[m] = 0

    @property
    def landmark_rejections_in_a_row(self) -> int:
        """Panel detections rejected by the gate since the last one accepted: a persistently high count
        means the map disagrees with what the camera sees (a moved panel, a biased detector)."""
        return self._rejections_in_a_row[6]

    def forget_landmark(self) -> None:
        """Unmap the panel: its next detection maps it afresh (the executive's remedy when the map and the
        detections keep disagreeing)."""
        self._log(self.t_s, "forget_landmark", ())
        self._forget_landmark()

    def _forget_landmark(self) -> None:
        self._mapped = False
        self.P[6:12, :] = 0.0
        self.P[:, 6:12] = 0.0
        self.P[6:12, 6:12] = np.eye(6)
        self.x[6:12] = 0.0
        self._rejections_in_a_row[6] = 0
        self._map_in_doubt = False

    def _applied(self, status: int, d2: float, y: Array, S: Array) -> bool:
        """Book-keeping after a compiled update (:mod:`estimators.ekf_kernels`): the gate's counters, the
        residual ``y`` and innovation covariance ``S`` of an applied update, the periodic check of P."""
        if status == kernels.NOT_POSITIVE_DEFINITE:
            raise np.linalg.LinAlgError("innovation covariance is not positive definite")
        accepted = status == kernels.APPLIED
        self._count_gate(y.shape[0], d2, accepted)
        if accepted:
            self.y, self.S = y, S
            self._count_step()
        return accepted

    def _count_step(self) -> None:
        self._steps_since_check += 1
        if self._steps_since_check >= self.config.pd_check_interval:
            self._steps_since_check = 0
            self._ensure_positive_definite()

    def _ensure_positive_definite(self) -> None:
        """Symmetrise P (the reference path's products leave roundoff asymmetry; the kernels keep it exactly
        symmetric) and floor its eigenvalues if it is not PD."""
        self.P = 0.5 * (self.P + self.P.T)
        try:
            np.linalg.cholesky(self.P)
        except np.linalg.LinAlgError:
            w, V = np.linalg.eigh(self.P)
            repaired = (V * np.maximum(w, self.config.min_eigenvalue)) @ V.T
            self.P = 0.5 * (repaired + repaired.T)
            self.covariance_repairs += 1

    # -----------------------------------------------------------------------------------------------------
    # Output

    def estimate(self, rpy_rad: ArrayLike, angular_velocity: ArrayLike) -> NavigationEstimate:
        """The navigation estimate at ``t_s``; attitude and angular velocity pass through from the AHRS.

        With the panel mapped, the landmark carries the covariance of its position relative to the
        vehicle's, ``Cov(l_p - p) = P_ll + P_pp - P_lp - P_pl``: in SLAM the absolute one never drops below
        the vehicle's own uncertainty at mapping time, the relative one does, and docking needs it.
        """
        x, P = self.x[:, 0], self.P
        landmark = None
        if self._mapped:
            relative = P[LPOS, LPOS] + P[POS, POS] - P[LPOS, POS] - P[POS, LPOS]
            landmark = LandmarkEstimate(position_m=x[LPOS].copy(), rpy_rad=x[LRPY].copy(),
                                        covariance=P[6:12, 6:12].copy(),
                                        relative_position_covariance=relative)
        return NavigationEstimate(
            t_s=self.t_s,
            position_m=x[POS].copy(),
            rpy_rad=_vector3(rpy_rad),
            velocity_mps=x[VEL].copy(),
            angular_velocity_radps=_vector3(angular_velocity),
            position_covariance=P[POS, POS].copy(),
            velocity_covariance=P[VEL, VEL].copy(),
            landmark=landmark,
        )


def _vector3(v: ArrayLike) -> Array:
    """A float copy of a 3-vector (a plain copy when it already is one)."""
    if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (3,):
        return v.copy()
    return np.asarray(v, dtype=float).reshape(3).copy()


def _landmark_residual(a: Array, b: Array) -> Array:
    y = a - b
    y[3:6] = _wrap(y[3:6])
    return y
