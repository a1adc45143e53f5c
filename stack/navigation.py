"""The navigation service: the paper's EKF-SLAM (:class:`iauv.estimators.ekf_slam.EkfSlam`, sec. III)
fed with the raw DVL, AHRS, depth and GPS readings and with the panel detections.

:class:`NavigationService` is what :class:`iauv.stack.vehicle.VehicleStack` runs after each batch of
readings:

- every AHRS reading predicts the filter to its time with its attitude (the paper's filter takes the AHRS
  orientation as a control input, eq. 2) and becomes the current attitude and angular rate;
- DVL (body velocity), depth and GPS readings update it (eq. 3, with the Mahalanobis gate of ``ekf.yaml``);
- a panel detection becomes the landmark measurement of eq. (4): the panel's position in the vehicle frame
  and its orientation in the world (:func:`iauv.estimators.ekf_slam.landmark_measurement`), skipped when
  no attitude is recent enough (0.2 s) to express it.

**Docked navigation mode.** While the stack's docked-state estimate (:mod:`iauv.stack.docking`) says
docked, the probes are held in the panel's funnels by the push (paper sec. IV), and the front camera is too
close to see the panel: nothing but the DVL informs the position, and dead reckoning integrates the DVL's
error (its per-run offset of about 1 mm/s, ``sensors.yaml``, is some 6 cm a minute) until the estimate
leaves the seats and the docked-state estimate says the vehicle was pushed out while it was not. The
vehicle's own knowledge that it is seated is information the filter lacks: a vehicle held by the funnels
does not move. So, while docked (:meth:`NavigationService.set_docked`), every DVL reading is fused as
usual and followed by a position pseudo-measurement, an anchor: the vehicle is where it was when the mode
began (eq. 3 with z = that position estimate, H = [I 0 ...], standard deviation ``anchor_std_m``, the
hull's play in the seats). The DVL still tracks the hull's millimetre motion in the seats (and the
controller's velocity feedback is unchanged), while its offset can no longer integrate: the anchor bounds
the estimate's departure to millimetres. The anchor is dropped while the DVL sees motion:
``motion_readings`` readings in a row with an axis above ``still_speed_mps`` (``docked_navigation`` in
``stack/stack.yaml``). A real push-out (a gust stronger than the push) moves the vehicle at decimetres per
second within a fraction of a second, the position follows the real motion, and the docked-state estimate
ends docked as before; once the DVL sees the vehicle still again, it is anchored where it then is.
A single reading above the threshold, the DVL's noise about a still vehicle, keeps the anchor. The mode
reads no truth: the docked estimate comes from the commanded push, the filter's speed and its position
relative to the mapped panel. A vehicle pushed out also stops resisting the push (the DVL sees it move
forward or back); that, too, is motion the DVL reports, so no other sensor is needed.

:meth:`NavigationService.estimate` is the behaviour side's ``vehicle.navigation.estimate()``; it is cached
until the filter changes. The filter's implementation (compiled kernels or filterpy's
``ExtendedKalmanFilter``) is chosen in ``estimators/ekf.yaml`` (``implementation``).

    nav = NavigationService(load_ekf_config(), T_body_front, initial_position_m=fix, initial_std_m=0.3)
    nav.feed(devices)
    nav.estimate().position_m
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field

from iauv.estimators.config import EkfConfig
from iauv.estimators.ekf_slam import EkfSlam, landmark_measurement
from iauv.geometry import Array
from iauv.vehicles.hal import Detection, DvlReading, NavigationEstimate, RawDevices
from iauv.vehicles.layout import Positive, Strict

#: A panel detection needs an attitude at most this old to be expressed in the world (s): two AHRS periods
#: at 10 Hz.
MAX_ATTITUDE_AGE_S = 0.2


class DockedNavigationConfig(Strict):
    """The ``docked_navigation`` section of ``stack/stack.yaml`` (the docked navigation mode)."""

    still_speed_mps: Positive          # while docked, a DVL reading with every axis at most this is "still"
    anchor_std_m: Positive             # the position anchor's standard deviation
    motion_readings: Annotated[int, Field(ge=1)]   # this many non-still readings in a row are motion


class NavigationService:
    """The EKF-SLAM on the raw navigation readings and the panel detections (see the module docstring)."""

    def __init__(self, config: EkfConfig, T_body_front_camera: Array, *, initial_position_m: ArrayLike,
                 initial_std_m: float, t0_s: float = 0.0,
                 docked_navigation: DockedNavigationConfig | None = None) -> None:
        self.ekf = EkfSlam(config, np.asarray(initial_position_m, dtype=float), initial_std_m, t0_s=t0_s)
        self._docked_cfg = docked_navigation
        self.docked = False                            # the docked navigation mode (set_docked)
        self.anchor_updates = 0                        # docked: position anchors applied
        self._anchor_m: Array | None = None            # docked: where the vehicle is held
        self._moving_readings = 0                      # docked: non-still DVL readings in a row
        self._T_body_front = T_body_front_camera
        self.rpy_rad: Array = np.zeros(3)              # the latest AHRS attitude
        self.angular_velocity_radps: Array = np.zeros(3)
        self._ahrs_t_s = -math.inf
        self._readings_fed = 0
        self._version = 0
        self._cache: tuple[int, NavigationEstimate] | None = None

    @property
    def mapped(self) -> bool:
        """Whether the panel is in the map."""
        return bool(self.ekf.mapped)

    def feed(self, devices: RawDevices) -> None:
        """Apply the readings taken since the last call (nothing to do when the devices took none)."""
        taken = devices.readings_taken()
        if taken == self._readings_fed:
            return
        self._readings_fed = taken
        ekf = self.ekf
        changed = False
        for r in devices.read_ahrs():
            ekf.predict_to(r.t_s, r.rpy_rad)
            self.rpy_rad = np.asarray(r.rpy_rad, dtype=float)
            self.angular_velocity_radps = np.asarray(r.angular_velocity_radps, dtype=float)
            self._ahrs_t_s = r.t_s
            changed = True
        for r in devices.read_dvl():
            changed |= self._update_velocity(r)
        for r in devices.read_depth():
            changed |= ekf.update_depth(r)
        for r in devices.read_gps():
            changed |= ekf.update_gps(r)
        if changed:
            self._version += 1

    def set_docked(self, docked: bool) -> None:
        """Enter or leave the docked navigation mode (see the module docstring); without a
        ``docked_navigation`` configuration the mode has no effect."""
        self.docked = bool(docked)

    def _update_velocity(self, r: DvlReading) -> bool:
        """A DVL reading into the filter and, in the docked mode while the DVL does not see motion, the
        position anchor after it (see the module docstring)."""
        cfg, ekf = self._docked_cfg, self.ekf
        changed = ekf.update_dvl(r, self.rpy_rad)
        if not self.docked or cfg is None:
            self._moving_readings = 0
            self._anchor_m = None
            return changed
        v = np.asarray(r.velocity_mps, dtype=float)
        still = bool(np.all(np.abs(v) <= cfg.still_speed_mps))    # NaN is not still
        self._moving_readings = 0 if still else self._moving_readings + 1
        if self._moving_readings >= cfg.motion_readings:
            self._anchor_m = None                                 # the DVL sees motion: no anchor
            return changed
        if self._anchor_m is None:
            if not still:
                return changed
            self._anchor_m = ekf.x[0:3, 0].copy()                 # held here from now on
        self.anchor_updates += 1
        return ekf.update_position_anchor(ekf.t_s, self._anchor_m, cfg.anchor_std_m) or changed

    def update_landmark(self, det: Detection) -> None:
        """A panel detection as the paper's landmark measurement (eq. 4)."""
        if det.t_s - self._ahrs_t_s > MAX_ATTITUDE_AGE_S:
            return
        z, R = landmark_measurement(self._T_body_front, det.T_camera_object, det.covariance, self.rpy_rad)
        if self.ekf.update_landmark(det.t_s, z, R, self.rpy_rad):
            self._version += 1

    def state(self) -> Array:
        """The filter's state vector (12,) as it is now, without building an estimate (eq. 1)."""
        return self.ekf.x[:, 0]

    def forget_panel(self) -> None:
        """Unmap the panel (the filter's ``forget_landmark``): its next detection maps it afresh."""
        self.ekf.forget_landmark()
        self._version += 1

    def estimate(self) -> NavigationEstimate:
        cached = self._cache
        if cached is not None and cached[0] == self._version:
            return cached[1]
        est = self.ekf.estimate(self.rpy_rad, self.angular_velocity_radps)
        self._cache = (self._version, est)
        return est
