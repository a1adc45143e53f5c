"""The arm service: joint-velocity requests with expiry, the jaw, the encoders' initialisation and the
visual-servo joint estimate (paper sec. VI, eqs. 12-14), over the arm's raw devices.

:class:`ArmService` is the behaviour side's ``vehicle.arm`` (:class:`iauv.vehicles.hal.Arm`):

- ``request_joint_velocities(qdot, requester)`` stores a request stamped with the current time; every
  physics step :meth:`ArmService.command` sends it to the drivers while it is younger than
  ``arm_request_expiry_s`` (``stack/stack.yaml``), then zeros once (an idle arm is not re-commanded);
- ``set_zero()`` asks the drivers to zero the relative hall encoders (the behaviour has driven every
  joint against its limit first) and forgets the visual-servo offsets;
- ``state()`` is the hall readings plus the visual-servo offsets (eq. 14) once initialised: every
  jaw-marker detection refreshes the offsets (eq. 13) through a
  :class:`iauv.estimators.visual_servo.VisualServoJointEstimator` whose camera-to-base transform ``^bM_c``
  comes from the layout (``inv(T_body_arm_base) T_body_stereo_left``: the calibration of eq. 12).

    arm = ArmService(devices, load_arm_config(), layout, load_stack_config())
    arm.request_joint_velocities([0.0, 0.1, 0.0, 0.0], requester="test")
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from iauv.estimators.visual_servo import VisualServoJointEstimator
from iauv.geometry import Array, inv_T
from iauv.stack.config import StackConfig
from iauv.vehicles.arm_kinematics import ArmConfig, ArmKinematics
from iauv.vehicles.hal import ArmState, RawDevices
from iauv.vehicles.layout import LayoutConfig, T_body_arm_base, T_body_stereo


@dataclass
class ArmRequest:
    qdot_radps: Array
    requester: str
    stamp_s: float


class ArmService:
    """The arm as behaviours see it, over the arm's raw devices (see the module docstring)."""

    def __init__(self, devices: RawDevices, arm_config: ArmConfig, layout: LayoutConfig,
                 config: StackConfig) -> None:
        self._devices = devices
        self.cfg = arm_config
        self.kin = ArmKinematics(arm_config)          # the nominal model, as the vehicle's software has
        T_body_base = T_body_arm_base(layout)
        self.T_base_camera = inv_T(T_body_base) @ T_body_stereo(layout, "left")   # ^bM_c (eq. 12)
        self.estimator = VisualServoJointEstimator(self.kin, self.T_base_camera, arm_config.T_marker_ee(),
                                                   max_jump_rad=config.servo_max_jump_rad)
        self._expiry_s = config.arm_request_expiry_s
        self._request: ArmRequest | None = None
        self._commanded = False
        self.initialised = False
        self.servo_updates = 0

    # -- the behaviour side (iauv.vehicles.hal.Arm)
    def state(self) -> ArmState:
        r = self._devices.read_joint_encoders()
        hall = np.asarray(r.hall_counts_rad, dtype=float)
        return ArmState(t_s=float(self._devices.now_s()), joint_positions_rad=self.joint_estimate(hall),
                        hall_positions_rad=hall.copy(), initialised=self.initialised,
                        jaw_closed=self._devices.jaw_closed(), at_limits=tuple(r.at_limits))

    def request_joint_velocities(self, qdot_radps: ArrayLike, requester: str) -> None:
        self._request = ArmRequest(np.asarray(qdot_radps, dtype=float).copy(), requester,
                                   self._devices.now_s())

    def set_jaw(self, closed: bool) -> None:
        self._devices.set_jaw(bool(closed))

    def set_zero(self) -> None:
        self._devices.zero_joint_encoders()
        self.estimator.reset()
        self.initialised = True

    # -- the stack's side
    @property
    def request(self) -> ArmRequest | None:
        """The last joint-velocity request (active or expired), None after a stop."""
        return self._request

    def joint_estimate(self, hall_rad: Array) -> Array:
        """The joints from hall readings: plus the visual-servo offsets (eq. 14) once initialised."""
        return self.estimator.joints(hall_rad) if self.initialised else hall_rad.copy()

    def command(self, t_s: float) -> None:
        """Send the active request to the drivers (every physics step), or zeros once when it expired."""
        req = self._request
        active = req is not None and t_s - req.stamp_s <= self._expiry_s
        if active or self._commanded:
            self._devices.set_joint_velocities(req.qdot_radps if active and req is not None
                                               else np.zeros(len(self.cfg.joints)))
            self._commanded = active

    def stop(self) -> None:
        """Forget the request (the arm stops at the next step)."""
        self._request = None

    def servo_update(self, T_camera_marker: Array, t_s: float) -> None:
        """A jaw-marker detection: refresh the visual-servo offsets (eq. 13), once initialised."""
        if not self.initialised:
            return
        if self.estimator.update(T_camera_marker, self._devices.read_joint_encoders().hall_counts_rad, t_s):
            self.servo_updates += 1
