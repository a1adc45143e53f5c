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

:meth:`NavigationService.estimate` is the behaviour side's ``vehicle.navigation.estimate()``; it is cached
until the filter changes. The filter's implementation (compiled kernels or filterpy's
``ExtendedKalmanFilter``) is chosen in ``estimators/ekf.yaml`` (``implementation``).

    nav = NavigationService(load_ekf_config(), T_body_front, initial_position_m=fix, initial_std_m=0.3)
    nav.feed(devices)
    nav.estimate().position_m
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from iauv.estimators.config import EkfConfig
from iauv.estimators.ekf_slam import EkfSlam, landmark_measurement
from iauv.geometry import Array
from iauv.vehicles.hal import Detection, NavigationEstimate, RawDevices

#: A panel detection needs an attitude at most this old to be expressed in the world (s): two AHRS periods
#: at 10 Hz.
MAX_ATTITUDE_AGE_S = 0.2


class NavigationService:
    """The EKF-SLAM on the raw navigation readings and the panel detections (see the module docstring)."""

    def __init__(self, config: EkfConfig, T_body_front_camera: Array, *, initial_position_m: ArrayLike,
                 initial_std_m: float, t0_s: float = 0.0) -> None:
        self.ekf = EkfSlam(config, np.asarray(initial_position_m, dtype=float), initial_std_m, t0_s=t0_s)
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
            changed |= ekf.update_dvl(r, self.rpy_rad)
        for r in devices.read_depth():
            changed |= ekf.update_depth(r)
        for r in devices.read_gps():
            changed |= ekf.update_gps(r)
        if changed:
            self._version += 1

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

    def estimate(self) -> NavigationEstimate:
        cached = self._cache
        if cached is not None and cached[0] == self._version:
            return cached[1]
        est = self.ekf.estimate(self.rpy_rad, self.angular_velocity_radps)
        self._cache = (self._version, est)
        return est
