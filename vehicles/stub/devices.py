"""The stub's devices: a simulated Girona 500's sensors and actuators behind
:class:`iauv.vehicles.hal.RawDevices`, with the simulation's own controls (time, truth, faults) beside them.

:class:`StubDevices` holds the simulated world of one run and nothing of the vehicle's software:

- the world (:class:`~iauv.vehicles.stub.world.StubWorld`): the vehicle's dynamics, the thrusters, the
  tank's currents, the panel and the contact between them, the navigation sensors (DVL, AHRS, depth, GPS)
  and the scenario's faults;
- the arm, its relative hall encoders and jaw, the valve and the hot stab
  (:class:`~iauv.vehicles.stub.intervention.Intervention`);
- the cameras: ``capture("front" | "stereo", ...)`` renders images (:class:`FrontCamera`,
  :class:`StereoCamera`); ``read_detections`` is the modelled perception as a simulated detection sensor
  (:class:`iauv.perception.modelled.ModelledPerception`: the detections a detector would give, computed
  from the true geometry under the same visibility rules, for ``--perception model``). A
  ``camera_blackout`` fault darkens the front image (its detector then finds nothing) and gives no stereo
  frame; the modelled sensor gives nothing during a blackout.

The vehicle's software (filter, controllers, detectors, the arm's control and visual servo) is
:class:`iauv.stack.vehicle.VehicleStack`, which drives these devices through ``RawDevices`` only; the
stub knows nothing of it. One physics step is :meth:`StubDevices.step`: the arm and the intervention
objects, then the world with the last thruster setpoints (the sensors take their readings due at the end).

Simulation control (not part of ``RawDevices``; no decision may use it): :meth:`step`, :meth:`truth`,
:meth:`inject` and :meth:`clear` of faults, :meth:`dropped_detectors` (the ``detection_dropout`` faults,
which the run's composition hands to the stack's fault hook) and :meth:`position_fix` (the initial
acoustic fix the filter starts from).

All randomness comes from one ``numpy.random.Generator`` seeded with the run's seed and split with
``spawn`` into independent streams (world, initial fix, front camera, arm and stereo camera), so the
perception mode does not change the navigation noise.

    devices = StubDevices(seed=1, scenario=load_scenario("vehicles/stub/scenarios/tank_current.yaml"))
    devices.set_thruster_setpoints(np.zeros(5))
    devices.step()
    devices.read_dvl()
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from iauv.geometry import Array
from iauv.perception.modelled import ModelledPerception
from iauv.vehicles.cameras import CameraConfig, load_camera_config
from iauv.vehicles.hal import (
    AhrsReading,
    CameraImage,
    DepthReading,
    Detection,
    DetectionKind,
    DvlReading,
    GpsReading,
    JointEncoderReading,
)
from iauv.vehicles.stub.config import StubConfig, load_stub_config
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.front_camera import FrontCamera
from iauv.vehicles.stub.intervention import Intervention
from iauv.vehicles.stub.scenario import Scenario
from iauv.vehicles.stub.world import StubWorld

_STEREO_KINDS = (DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER)


class StubDevices:
    """The simulated devices of one run (see the module docstring). ``start`` overrides the scenario's start
    distribution; ``config`` the configuration files."""

    def __init__(self, seed: int, scenario: Scenario | None = None, *, config: StubConfig | None = None,
                 start: RigidBodyState | None = None) -> None:
        self.seed = int(seed)
        self.scenario = scenario or Scenario.default()
        self.config = config or load_stub_config()
        self.rng = np.random.default_rng(self.seed)
        rng_world, self._rng_fix, self._rng_front, rng_arm = self.rng.spawn(4)
        self.world = StubWorld(self.config, self.scenario, rng_world, start=start)
        self.dt_s = self.world.dt_s
        self.cameras: CameraConfig = load_camera_config()
        self.modelled = ModelledPerception(self.cameras, self.config.panel, self.config.layout)
        self._front_camera: FrontCamera | None = None
        self.intervention = Intervention(self.world, self.config.panel, self.config.layout, self.cameras,
                                         self.modelled, rng_arm)
        self._setpoints: Array = np.zeros(len(self.config.params.thrusters))
        self._failures_seen = self.world.thrusters.failures
        self._failed = self.world.thrusters.failed

    # ------------------------------------------------------------------------------------------------------
    # RawDevices: actuators

    def now_s(self) -> float:
        return self.world.t_s

    def set_thruster_setpoints(self, setpoints: Array) -> None:
        self._setpoints = setpoints

    def thruster_failures(self) -> tuple[bool, ...]:
        bank = self.world.thrusters
        if bank.failures != self._failures_seen:
            self._failures_seen = bank.failures
            self._failed = bank.failed
        return self._failed

    def thruster_names(self) -> tuple[str, ...]:
        return self.world.thrusters.names

    def set_joint_velocities(self, qdot_radps: Array) -> None:
        self.intervention.command_arm(qdot_radps)

    def set_jaw(self, closed: bool) -> None:
        self.intervention.set_jaw(closed)

    # ------------------------------------------------------------------------------------------------------
    # RawDevices: the arm's sensors

    def read_joint_encoders(self) -> JointEncoderReading:
        return self.intervention.read_encoders()

    def zero_joint_encoders(self) -> None:
        self.intervention.set_zero()

    def jaw_closed(self) -> bool:
        return self.intervention.arm.jaw_closed

    # ------------------------------------------------------------------------------------------------------
    # RawDevices: navigation sensors (readings since the last call)

    def read_dvl(self) -> list[DvlReading]:
        return self.world.read_dvl()

    def read_ahrs(self) -> list[AhrsReading]:
        return self.world.read_ahrs()

    def read_depth(self) -> list[DepthReading]:
        return self.world.read_depth()

    def read_gps(self) -> list[GpsReading]:
        return self.world.read_gps()

    def readings_taken(self) -> int:
        """How many navigation readings the sensors have taken so far (a cheap test for new ones)."""
        return self.world.sensors.taken

    # ------------------------------------------------------------------------------------------------------
    # RawDevices: cameras

    def _blackout(self, camera: str) -> bool:
        return self.world.fault_active("camera_blackout", camera=camera)

    def capture(self, camera: str, looking_for: Sequence[DetectionKind]) -> list[CameraImage]:
        t = self.world.t_s
        if camera == "front":
            if self._front_camera is None:
                self._front_camera = FrontCamera(self.cameras, self.config.panel, self.config.layout)
            image = self._front_camera.render(self.world.T_world_body(), self.world.T_world_panel,
                                              self._rng_front)
            if self._blackout("front"):
                image = np.zeros_like(image)
            return [CameraImage(t, "front", image)]
        if camera == "stereo":
            if self._blackout("stereo"):
                return []
            return self.intervention.capture_stereo(t, [k for k in _STEREO_KINDS if k in looking_for])
        raise ValueError(f"no camera '{camera}': expected 'front' or 'stereo'")

    def read_detections(self, camera: str, kinds: Sequence[DetectionKind]) -> list[Detection | None]:
        t = self.world.t_s
        if camera == "front":
            if self._blackout("front"):
                return [None]
            return [self.modelled.panel(self.world.T_world_body(), self.world.T_world_panel, t,
                                        self._rng_front)]
        if camera == "stereo":
            if self._blackout("stereo"):
                return []
            return self.intervention.detect_modelled(t, [k for k in _STEREO_KINDS if k in kinds])
        raise ValueError(f"no camera '{camera}': expected 'front' or 'stereo'")

    # ------------------------------------------------------------------------------------------------------
    # Simulation control

    def step(self) -> None:
        """One physics step ``dt_s``: the arm and the intervention objects, then the world with the last
        thruster setpoints."""
        self.intervention.step(self.dt_s)
        self.world.step(self._setpoints)

    def position_fix(self, std_m: float) -> Array:
        """A position fix of the vehicle with ``std_m`` noise per axis (the acoustic fix a navigation filter
        starts from); drawn from its own stream."""
        return self.world.state.eta[:3] + self._rng_fix.normal(0.0, std_m, 3)

    @contextlib.contextmanager
    def detection_draws_undone(self) -> Iterator[None]:
        """Frames taken inside leave the detection sensor's random streams as they were: a frame that is
        not part of the run (an executive's warm-up frame over ROS, ``iauv.ros.devices``) does not shift
        the noise of the frames that are."""
        streams = (self._rng_front, self.intervention._rng_stereo)
        states = [g.bit_generator.state for g in streams]
        try:
            yield
        finally:
            for g, state in zip(streams, states, strict=True):
                g.bit_generator.state = state

    def dropped_detectors(self) -> frozenset[str]:
        """The detectors whose output an active ``detection_dropout`` fault discards."""
        return frozenset(str(f.params["detector"]) for f in self.world.active_faults
                         if f.kind == "detection_dropout")

    def fault_changes(self) -> int:
        """How many faults were injected or cleared so far (a cheap test for a change)."""
        return len(self.world.fault_log)

    def inject(self, fault: Any) -> None:
        """Inject a scenario fault now (the executive's node-triggered faults, tests)."""
        if self.intervention.handles(fault):
            self.intervention.inject(fault)
        else:
            self.world.inject(fault)

    def clear(self, fault: Any) -> None:
        if self.intervention.handles(fault):
            self.intervention.clear(fault)
        else:
            self.world.clear(fault)

    def truth(self) -> dict[str, Any]:
        """The true world: vehicle, panel, contact, thrusters, faults, valve, hot stab and arm."""
        truth = self.world.truth()
        truth.update(self.intervention.truth())
        held = self.intervention.active_faults()   # a node-triggered valve_stuck is held by the valve
        if held:
            truth["active_faults"] = [*truth["active_faults"], *(f.describe() for f in held)]
        return truth

