"""The vehicle stack: the behaviour-side :class:`iauv.vehicles.hal.Vehicle` over any
:class:`iauv.vehicles.hal.RawDevices`.

:class:`VehicleStack` is the vehicle's own software, the same on the stub and on a real Girona 500. It
composes:

- ``navigation`` (:class:`iauv.stack.navigation.NavigationService`): the EKF-SLAM on the raw DVL, AHRS,
  depth and GPS readings and on the panel detections (eqs. 1-4);
- ``motion`` (:class:`iauv.controllers.cascade.CascadeController` behind :class:`Motion`): the merged
  cola2-style requests, the cascade controller and the thruster allocation (Fig. 3), at
  ``control_rate_hz`` (``stack/stack.yaml``);
- ``perception`` (:class:`iauv.stack.perception.PerceptionService`): the detectors on the camera images,
  or the device's modelled detections;
- ``arm`` (:class:`iauv.stack.arm.ArmService`): joint-velocity requests with expiry, the encoders'
  initialisation and the visual-servo joint estimate (eqs. 12-14);
- the docked-state estimate (:class:`iauv.stack.docking.DockedEstimator`): ``docked()`` and the DOCKED
  and UNDOCKED events, from the commanded push, the filter's speed and its position relative to the
  mapped panel (no contact sensing); while docked, the navigation runs in its docked mode (the position
  anchored where the vehicle is held while the DVL sees it still, :mod:`iauv.stack.navigation`);
- ``events()`` (DOCKED, UNDOCKED, FAULT: a thruster driver's fault flag), ``safe_stop()``, ``surface()``.

Its public API, besides the :class:`~iauv.vehicles.hal.Vehicle` protocol, is the two halves of one control
cycle, which whoever owns the devices' time calls in this order:

1. :meth:`VehicleStack.act`: the controller's update and the docked-state estimate when due (thruster
   setpoints to the devices), then the arm's active request to the drivers;
2. (the devices advance: a simulation steps, a real vehicle's time passes)
3. :meth:`VehicleStack.sense`: the new navigation readings into the filter, the detectors due, the events.

A simulation calls them around every physics step (``iauv.tools.simulated``); an adapter to a real vehicle
calls them from its own loop at the sensors' pace. The stack never reads a simulator's truth.

    stack = VehicleStack(devices, description, perception="model", initial_position_m=fix,
                         initial_position_std_m=0.3)
    stack.motion.request(MotionRequest(...))
    stack.act(); devices.step(); stack.sense()
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from iauv.controllers.cascade import CascadeController
from iauv.estimators.config import EkfConfig, load_ekf_config
from iauv.geometry import Array
from iauv.stack.arm import ArmService
from iauv.stack.config import StackConfig, load_stack_config
from iauv.stack.docking import DockedEstimator
from iauv.stack.navigation import NavigationService
from iauv.stack.perception import PerceptionMode, PerceptionService
from iauv.vehicles.arm_kinematics import ArmConfig, load_arm_config
from iauv.vehicles.cameras import CameraConfig, load_camera_config
from iauv.vehicles.hal import (
    CameraImage,
    Event,
    MotionRequest,
    Priority,
    RawDevices,
    RequestKind,
    VehicleEvent,
    axes_mask,
)
from iauv.vehicles.layout import LayoutConfig, PanelConfig, T_body_front_camera, load_layout, load_panel
from iauv.vehicles.params import VehicleParams, load_vehicle_params

#: The ascent of :meth:`VehicleStack.surface`: heave w = -0.3 m/s (a slow, controlled ascent), at safety
#: priority, renewed by the stack every control cycle until the estimate is within ``SURFACE_DEPTH_M`` of
#: the surface or ``SURFACE_EXPIRY_S`` have passed, or a safe stop cancels it.
SURFACE_HEAVE_MPS = -0.3
SURFACE_EXPIRY_S = 60.0
SURFACE_DEPTH_M = 0.5          # this project's choice, as in cola2 mode (iauv.ros.cola2_vehicle)


@dataclass(frozen=True)
class VehicleDescription:
    """What the vehicle's software knows of the vehicle and of the panel it works on: the vehicle's
    parameters (thrusters), the sensors' and arm's mounting, the arm, the cameras and the panel."""

    params: VehicleParams
    layout: LayoutConfig
    panel: PanelConfig
    arm: ArmConfig
    cameras: CameraConfig

    @classmethod
    def load(cls) -> VehicleDescription:
        """The packaged description (``vehicles/config``)."""
        return cls(params=load_vehicle_params(), layout=load_layout(), panel=load_panel(),
                   arm=load_arm_config(), cameras=load_camera_config())


class Clock:
    """The devices' clock."""

    def __init__(self, devices: RawDevices) -> None:
        self._devices = devices

    def now_s(self) -> float:
        return self._devices.now_s()


class Motion:
    """Motion requests into the cascade controller (:class:`iauv.vehicles.hal.Motion`)."""

    def __init__(self, controller: CascadeController, clock: Clock) -> None:
        self.controller = controller
        self._clock = clock

    def request(self, request: MotionRequest) -> None:
        self.controller.request(request)

    def cancel(self, requester: str) -> None:
        self.controller.cancel(requester)

    def active_requests(self) -> list[MotionRequest]:
        return self.controller.active_requests(self._clock.now_s())


class VehicleStack:
    """The behaviour-side vehicle over raw devices (see the module docstring).

    ``perception`` is ``"images"`` (the detectors run on the devices' camera images) or ``"model"`` (the
    devices deliver the detections). ``initial_position_m`` and ``initial_position_std_m`` are the fix the
    filter starts from (an acoustic fix before the dive)."""

    def __init__(self, devices: RawDevices, description: VehicleDescription | None = None, *,
                 perception: PerceptionMode = "model", initial_position_m: ArrayLike,
                 initial_position_std_m: float, config: StackConfig | None = None,
                 ekf_config: EkfConfig | None = None) -> None:
        self.devices = devices
        self.description = description or VehicleDescription.load()
        self.config = config or load_stack_config()
        d = self.description
        self.controller = CascadeController(params=d.params)
        self._control_period_s = 1.0 / self.config.control_rate_hz
        self._next_control_s = 0.0
        self._setpoints: Array = np.zeros(len(d.params.thrusters))
        T_body_front = T_body_front_camera(d.layout)
        self.navigation = NavigationService(ekf_config or load_ekf_config(), T_body_front,
                                            initial_position_m=initial_position_m,
                                            initial_std_m=initial_position_std_m, t0_s=devices.now_s(),
                                            docked_navigation=self.config.docked_navigation)
        self.arm = ArmService(devices, d.arm, d.layout, self.config)
        self.perception = PerceptionService(devices, perception, d.cameras, d.panel, d.layout, d.arm,
                                            T_body_front, self.navigation, self.arm)
        self.clock = Clock(devices)
        self.motion = Motion(self.controller, self.clock)
        self.docked_estimator = DockedEstimator(self.config.docked, d.layout, d.panel)
        self._events: list[Event] = []
        self._docked = False
        self._was_docked = False
        self._surfacing_until_s: float | None = None    # an ascent in progress ends then at the latest
        self._failed_thrusters = devices.thruster_failures()

    # ------------------------------------------------------------------------------------------------------
    # The behaviour side (iauv.vehicles.hal.Vehicle)

    def events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def latest_images(self) -> list[CameraImage]:
        """Each camera's last image (:class:`iauv.vehicles.hal.CameraFeed`), for displays and logs."""
        return self.perception.latest_images()

    def docked(self) -> bool:
        """All probes seated in their funnels, as :class:`iauv.stack.docking.DockedEstimator` estimates it
        (at the control rate) from the commanded push, the filter's speed and its position relative to
        the mapped panel."""
        return self._was_docked

    def safe_stop(self) -> None:
        """Cancel every motion and arm request: zero thrust now, the arm still at the next step."""
        now_s = self.devices.now_s()
        self._surfacing_until_s = None
        for request in list(self.controller.active_requests(now_s)):
            self.controller.cancel(request.requester)
        self.arm.stop()
        self._setpoints = np.zeros_like(self._setpoints)
        self.devices.set_thruster_setpoints(self._setpoints)

    def surface(self) -> None:
        """Ascend: a twist request w = ``SURFACE_HEAVE_MPS`` at safety priority, which the stack renews at
        every control cycle (the controller lets no request outlive ``max_request_age_s`` unrenewed) until
        the navigation's depth is within ``SURFACE_DEPTH_M`` of the surface, ``SURFACE_EXPIRY_S`` have
        passed or :meth:`safe_stop` is called: the vehicle's own safe action, as cola2's
        ABORT_AND_SURFACE, whoever steps the stack afterwards (the simulation, or the ROS cycle)."""
        now_s = self.devices.now_s()
        self._surfacing_until_s = now_s + SURFACE_EXPIRY_S
        self._ask_to_ascend(now_s)

    @property
    def surfacing(self) -> bool:
        """Whether an ascent asked for by :meth:`surface` is still going on."""
        return self._surfacing_until_s is not None

    def _ask_to_ascend(self, now_s: float) -> None:
        self.controller.request(MotionRequest(
            kind=RequestKind.TWIST, values=(0.0, 0.0, SURFACE_HEAVE_MPS, 0.0, 0.0, 0.0),
            disable_axis=axes_mask("z"), requester="surface", priority=Priority.SAFETY_HIGH,
            stamp_s=now_s, expiry_s=SURFACE_EXPIRY_S))

    # ------------------------------------------------------------------------------------------------------
    # One control cycle

    def act(self) -> None:
        """First half of a cycle: the controller when due, then the arm's request to the drivers."""
        t = self.devices.now_s()
        if t + 1e-9 >= self._next_control_s:
            self._next_control_s += self._control_period_s
            nav = self.navigation
            x = nav.state()
            if self._surfacing_until_s is not None:
                if t < self._surfacing_until_s and float(x[2]) > SURFACE_DEPTH_M:
                    self._ask_to_ascend(t)
                else:
                    self._surfacing_until_s = None
                    self.controller.cancel("surface")
            self._setpoints = self.controller.update(t, x[0:3], nav.rpy_rad, x[3:6],
                                                     nav.angular_velocity_radps)
            self.devices.set_thruster_setpoints(self._setpoints)
            self._docked = self.docked_estimator.update(t, x, nav.mapped, self.push_force_n(t),
                                                        float(nav.rpy_rad[1]))
            nav.set_docked(self._docked)       # the docked navigation mode (iauv.stack.navigation)
        self.arm.command(t)

    def push_force_n(self, t_s: float) -> float:
        """The forward force the active wrench requests ask for now (0 without one)."""
        forces = [r.values[0] for r in self.controller.active_requests(t_s)
                  if r.kind == RequestKind.WRENCH and not r.disable_axis[0]]
        return max(forces, default=0.0)

    def sense(self) -> None:
        """Second half: new navigation readings, the detectors due, the vehicle events."""
        devices = self.devices
        self.navigation.feed(devices)
        t = devices.now_s()
        self.perception.run(t)
        docked = self._docked
        failed = devices.thruster_failures()
        if docked != self._was_docked or failed is not self._failed_thrusters:
            self._watch_events(t, docked, failed)

    def _watch_events(self, t_s: float, docked: bool, failed: tuple[bool, ...]) -> None:
        if docked != self._was_docked:
            self._events.append(Event(VehicleEvent.DOCKED if docked else VehicleEvent.UNDOCKED, t_s))
            self._was_docked = docked
        if failed != self._failed_thrusters:
            names = [n for n, f in zip(self.devices.thruster_names(), failed, strict=True) if f]
            self._events.append(Event(VehicleEvent.FAULT, t_s,
                                      f"thrusters failed: {', '.join(names) or 'none'}"))
        self._failed_thrusters = failed
