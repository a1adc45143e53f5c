"""The stub vehicle: the simulated world composed with the vehicle's own services behind the hardware
interface.

:class:`StubVehicle` is what missions are ticked against. It implements the behaviour side of
:mod:`vehicles.hal` (:class:`vehicles.hal.SimulatedVehicle`) by running, on every fixed physics step:

1. the world (:class:`vehicles.stub.world.StubWorld`): thrusters, current, panel contact, true dynamics and
   the raw navigation sensors;
2. the navigation filter (:class:`estimators.ekf_slam.EkfSlam`, the paper's EKF-SLAM) on the raw DVL,
   AHRS, depth and GPS readings and on the panel detections (eqs. 1-4);
3. at the control rate, the cascade controller (:class:`controllers.cascade.CascadeController`) on the
   filter's estimate and the merged motion requests (Fig. 3);
4. at the cameras' rates, perception: in ``images`` mode the front camera and stereo pair are rendered and
   the real detectors run on the images; in ``model`` mode detections are computed from the true geometry
   under the same visibility rules (:mod:`perception.modelled`);
5. the arm (:mod:`vehicles.stub.arm`) with its relative hall encoders and the visual-servo joint estimator,
   and the intervention objects (:mod:`vehicles.stub.intervention`).

Behaviours see only the filter's estimate and the detectors' outputs. The simulator's truth is reachable
through :meth:`StubVehicle.truth` for summaries and tests.

All randomness comes from one ``numpy.random.Generator`` seeded with the run's seed and split with
``spawn`` into independent streams, so the perception mode does not change the navigation noise.

    vehicle = make_stub_vehicle(seed=1, scenario="vehicles/stub/scenarios/tank_current.yaml")
    vehicle.motion.request(MotionRequest(...))
    vehicle.advance(0.1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from iauv.controllers.cascade import CascadeController
from iauv.errors import CommandLineError
from iauv.estimators.config import load_ekf_config
from iauv.estimators.ekf_slam import EkfSlam, landmark_measurement
from iauv.geometry import Array, inv_T, pose_to_T
from iauv.perception.modelled import ModelledPerception
from iauv.vehicles.arm_kinematics import ArmConfig
from iauv.vehicles.hal import (
    ArmState,
    Detection,
    DetectionKind,
    Event,
    MotionRequest,
    NavigationEstimate,
    VehicleEvent,
)
from iauv.vehicles.layout import T_body_front_camera
from iauv.vehicles.stub.camera_config import load_camera_config
from iauv.vehicles.stub.config import StubConfig, load_stub_config
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.intervention import Intervention
from iauv.vehicles.stub.scenario import Scenario, load_scenario
from iauv.vehicles.stub.world import StubWorld

PerceptionMode = Literal["images", "model"]
PERCEPTION_MODES: tuple[str, ...] = ("images", "model")


@dataclass(frozen=True)
class StubOptions:
    """Run options of the stub vehicle that are not physics (those live in the configuration files)."""

    perception: PerceptionMode = "model"
    control_rate_hz: float = 10.0          # cola2 runs its controllers at 10 Hz
    nav_init_std_m: float = 0.3            # initial position uncertainty, as after an acoustic fix
    request_expiry_s: float = 0.3          # arm requests expire like motion requests (3 control periods)


@dataclass
class _Stream:
    """A periodic producer (a camera) with its next due time."""

    period_s: float
    next_s: float = 0.0

    def due(self, t_s: float) -> bool:
        if t_s + 1e-9 >= self.next_s:
            self.next_s += self.period_s
            if self.next_s <= t_s:           # never fall behind by more than one period
                self.next_s = t_s + self.period_s
            return True
        return False


class _Clock:
    def __init__(self, vehicle: StubVehicle) -> None:
        self._v = vehicle

    def now_s(self) -> float:
        return self._v.world.t_s


class _Navigation:
    def __init__(self, vehicle: StubVehicle) -> None:
        self._v = vehicle

    def estimate(self) -> NavigationEstimate:
        return self._v._estimate()


class _Perception:
    def __init__(self, vehicle: StubVehicle) -> None:
        self._v = vehicle

    def latest(self, kind: DetectionKind) -> Detection | None:
        return self._v._detections.get(kind)

    def enable(self, kind: DetectionKind, enabled: bool) -> None:
        if enabled:
            self._v._enabled.add(kind)
        else:
            self._v._enabled.discard(kind)

    def enabled(self, kind: DetectionKind) -> bool:
        return kind in self._v._enabled


class _Motion:
    def __init__(self, vehicle: StubVehicle) -> None:
        self._v = vehicle

    def request(self, request: MotionRequest) -> None:
        self._v.controller.request(request)

    def cancel(self, requester: str) -> None:
        self._v.controller.cancel(requester)

    def active_requests(self) -> list[MotionRequest]:
        return self._v.controller.active_requests(self._v.world.t_s)


@dataclass
class _ArmRequest:
    qdot_radps: Array
    requester: str
    stamp_s: float


class _Arm:
    """The arm as behaviours see it; :mod:`vehicles.stub.intervention` simulates it. Joint-velocity
    requests expire like motion requests."""

    def __init__(self, vehicle: StubVehicle) -> None:
        self._v = vehicle

    def state(self) -> ArmState:
        return self._v.intervention.arm_state()

    def request_joint_velocities(self, qdot_radps: Array, requester: str) -> None:
        self._v._arm_request = _ArmRequest(np.asarray(qdot_radps, dtype=float).copy(), requester,
                                           self._v.world.t_s)

    def set_jaw(self, closed: bool) -> None:
        self._v.intervention.set_jaw(closed)

    def set_zero(self) -> None:
        self._v.intervention.set_zero()

    def config(self) -> ArmConfig:
        return self._v.intervention.arm_cfg

    def camera_calibration(self) -> Array:
        return self._v.intervention.camera_calibration

    def calibrate_camera(self, since_s: float) -> Array:
        return self._v.intervention.calibrate_camera(since_s)


@dataclass
class _PerceptionStats:
    frames: dict[str, int] = field(default_factory=dict)
    detections: dict[str, int] = field(default_factory=dict)

    def count(self, table: dict[str, int], key: str) -> None:
        table[key] = table.get(key, 0) + 1


class StubVehicle:
    """A simulated Girona 500 behind the hardware interface (see the module docstring)."""

    def __init__(self, seed: int, scenario: Scenario | None = None, options: StubOptions | None = None, *,
                 config: StubConfig | None = None, start: RigidBodyState | None = None) -> None:
        self.seed = int(seed)
        self.options = options or StubOptions()
        if self.options.perception not in PERCEPTION_MODES:
            raise CommandLineError(f"perception mode must be one of {', '.join(PERCEPTION_MODES)}, "
                                   f"got '{self.options.perception}'")
        self.scenario = scenario or Scenario.default()
        self.config = config or load_stub_config()
        self.rng = np.random.default_rng(self.seed)
        rng_world, rng_nav, rng_perception, rng_arm = self.rng.spawn(4)
        self._rng_perception = rng_perception
        self._rng_arm = rng_arm

        self.world = StubWorld(self.config, self.scenario, rng_world, start=start)
        self.dt_s = self.world.dt_s
        self.controller = CascadeController(params=self.config.params)
        self._control_period_s = 1.0 / self.options.control_rate_hz
        self._next_control_s = 0.0
        self._setpoints = np.zeros(len(self.config.params.thrusters))

        # Navigation: the filter starts near the truth, as after an acoustic position fix.
        true_p = self.world.state.eta[:3]
        std = self.options.nav_init_std_m
        self.ekf = EkfSlam(load_ekf_config(), true_p + rng_nav.normal(0.0, std, 3), std, t0_s=0.0)
        self._rpy = np.zeros(3)
        self._omega = np.zeros(3)
        self._ahrs_t_s = -math.inf
        self._readings_fed = 0
        self._estimate_cache: tuple[int, NavigationEstimate] | None = None
        self._filter_version = 0

        # Perception.
        self.cameras = load_camera_config()
        self._T_body_front = T_body_front_camera(self.config.layout)
        self._front_stream = _Stream(self.cameras.front.period_s)
        self._stereo_stream = _Stream(self.cameras.stereo.period_s)
        self._enabled: set[DetectionKind] = {DetectionKind.PANEL}
        self._detections: dict[DetectionKind, Detection] = {}
        self.perception_stats = _PerceptionStats()
        self._modelled = ModelledPerception(self.cameras, self.config.panel, self.config.layout)
        self._panel_detector: Any = None
        self._front_camera: Any = None
        if self.options.perception == "images":
            from iauv.perception.panel import PanelDetector
            from iauv.vehicles.stub.front_camera import FrontCamera

            self._front_camera = FrontCamera(self.cameras, self.config.panel, self.config.layout)
            self._panel_detector = PanelDetector.from_config(self.config.panel,
                                                             self.cameras.front.intrinsics())

        # The arm and the intervention objects (valve, hot stab).
        self._arm_request: _ArmRequest | None = None
        self._arm_commanded = False
        self.intervention = Intervention(self, rng_arm)

        # Events.
        self._events: list[Event] = []
        self._was_docked = self.world.docked
        self._failed_thrusters = tuple(self.world.thrusters.failed)
        self._failures_seen = self.world.thrusters.failures

        # The behaviour side.
        self.clock = _Clock(self)
        self.navigation = _Navigation(self)
        self.perception = _Perception(self)
        self.motion = _Motion(self)
        self.arm = _Arm(self)

    # ------------------------------------------------------------------------------------------------------
    # The simulated-vehicle protocol

    def now_s(self) -> float:
        return self.world.t_s

    def advance(self, dt_s: float) -> None:
        """Advance the simulation by ``dt_s`` in fixed physics steps."""
        n = max(1, int(round(dt_s / self.dt_s)))
        for _ in range(n):
            self._step()

    def events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def docked(self) -> bool:
        """Contact sensing: all three probes seated in their funnels."""
        return bool(self.world.docked)

    def safe_stop(self) -> None:
        for request in list(self.controller.active_requests(self.world.t_s)):
            self.controller.cancel(request.requester)
        self._arm_request = None
        self._setpoints = np.zeros_like(self._setpoints)

    def surface(self) -> None:
        """Ask for an ascent: a twist request w = -0.3 m/s at safety priority, renewed by the runner's
        final ticks (or expiring, leaving the vehicle idle: the Girona 500 floats up slowly when idle)."""
        from iauv.vehicles.hal import Priority, RequestKind, axes_mask

        self.controller.request(MotionRequest(
            kind=RequestKind.TWIST, values=(0.0, 0.0, -0.3, 0.0, 0.0, 0.0), disable_axis=axes_mask("z"),
            requester="surface", priority=Priority.SAFETY_HIGH, stamp_s=self.world.t_s, expiry_s=60.0))

    def truth(self) -> dict[str, Any]:
        truth = self.world.truth()
        truth["navigation"] = {
            "mapped": bool(self.ekf.mapped),
            "position_error_m": (self.ekf.x[0:3, 0] - np.asarray(truth["vehicle"]["position_m"])).tolist(),
        }
        truth.update(self.intervention.truth())
        return truth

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

    # ------------------------------------------------------------------------------------------------------
    # One physics step

    def _step(self) -> None:
        world = self.world
        t = world.t_s
        if t + 1e-9 >= self._next_control_s:
            self._next_control_s += self._control_period_s
            x = self.ekf.x[:, 0]          # the filter's state as the estimate has it, without building one
            self._setpoints = self.controller.update(t, x[0:3], self._rpy, x[3:6], self._omega)
        req = self._arm_request
        active = req is not None and t - req.stamp_s <= self.options.request_expiry_s
        if active or self._arm_commanded:        # an idle arm is not re-commanded every step
            self.intervention.command_arm(req.qdot_radps if active else None)
            self._arm_commanded = active
        self.intervention.step(self.dt_s)
        world.step(self._setpoints)
        if world.sensors.taken != self._readings_fed:     # new navigation readings to feed
            self._readings_fed = world.sensors.taken
            self._feed_navigation()
        self._run_perception()
        if world.docked != self._was_docked or world.thrusters.failures != self._failures_seen:
            self._watch_events()

    def _feed_navigation(self) -> None:
        world, ekf = self.world, self.ekf
        changed = False
        for r in world.read_ahrs():
            ekf.predict_to(r.t_s, r.rpy_rad)
            self._rpy = np.asarray(r.rpy_rad, dtype=float)
            self._omega = np.asarray(r.angular_velocity_radps, dtype=float)
            self._ahrs_t_s = r.t_s
            changed = True
        for r in world.read_dvl():
            changed |= ekf.update_dvl(r, self._rpy)
        for r in world.read_depth():
            changed |= ekf.update_depth(r)
        for r in world.read_gps():
            changed |= ekf.update_gps(r)
        if changed:
            self._filter_version += 1

    def _estimate(self) -> NavigationEstimate:
        cached = self._estimate_cache
        if cached is not None and cached[0] == self._filter_version:
            return cached[1]
        est = self.ekf.estimate(self._rpy, self._omega)
        self._estimate_cache = (self._filter_version, est)
        return est

    # ------------------------------------------------------------------------------------------------------
    # Perception

    def _T_world_body(self) -> Array:
        return self.world.T_world_body()

    def _blackout(self, camera: str) -> bool:
        return self.world.fault_active("camera_blackout", camera=camera)

    def _dropped(self, detector: str) -> bool:
        return self.world.fault_active("detection_dropout", detector=detector)

    def _run_perception(self) -> None:
        t = self.world.t_s
        if DetectionKind.PANEL in self._enabled and self._front_stream.due(t):
            self.perception_stats.count(self.perception_stats.frames, "front")
            det = self._detect_panel(t)
            if det is not None and not self._dropped("panel"):
                self._detections[DetectionKind.PANEL] = det
                self.perception_stats.count(self.perception_stats.detections, "panel")
                self._update_landmark(det)
        if self._stereo_stream.due(t):
            stereo_kinds = {DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER}
            if self._enabled & stereo_kinds:
                self.perception_stats.count(self.perception_stats.frames, "stereo")
                for det in self.intervention.detect(t, self._enabled, blackout=self._blackout("stereo")):
                    if self._dropped(det.kind.value):
                        continue
                    self._detections[det.kind] = det
                    self.perception_stats.count(self.perception_stats.detections, det.kind.value)

    def _detect_panel(self, t: float) -> Detection | None:
        T_world_body = self._T_world_body()
        T_world_panel = self.world.T_world_panel
        if self.options.perception == "model":
            if self._blackout("front"):
                return None
            return self._modelled.panel(T_world_body, T_world_panel, t, self._rng_perception)
        image = self._front_camera.render(T_world_body, T_world_panel, self._rng_perception)
        if self._blackout("front"):
            image = np.zeros_like(image)
        return self._panel_detector.detect(image, t, roi_hint=self._panel_roi())

    def _panel_roi(self) -> Any:
        """Where the filter expects the panel in the front image (None before it is mapped)."""
        if not self.ekf.mapped:
            return None
        from iauv.perception.panel import panel_roi

        est = self._estimate()
        lm = est.landmark
        assert lm is not None
        T_world_body = pose_to_T(est.position_m, est.rpy_rad)
        T_world_panel = pose_to_T(lm.position_m, lm.rpy_rad)
        T_camera_panel = inv_T(T_world_body @ self._T_body_front) @ T_world_panel
        tex = self.config.panel.texture
        return panel_roi(self.cameras.front.intrinsics(), T_camera_panel, (tex.width_m, tex.height_m),
                         margin_px=self.cameras.panel_detector.roi_margin_px)

    def _update_landmark(self, det: Detection) -> None:
        """A panel detection as the paper's landmark measurement (eq. 4): the panel's position in the
        vehicle frame and its orientation in the world."""
        if det.t_s - self._ahrs_t_s > 0.2:   # no recent attitude to express the panel in the world
            return
        z, R = landmark_measurement(self._T_body_front, det.T_camera_object, det.covariance, self._rpy)
        if self.ekf.update_landmark(det.t_s, z, R, self._rpy):
            self._filter_version += 1

    # ------------------------------------------------------------------------------------------------------
    # Events

    def _watch_events(self) -> None:
        docked = bool(self.world.docked)
        if docked != self._was_docked:
            kind = VehicleEvent.DOCKED if docked else VehicleEvent.UNDOCKED
            self._events.append(Event(kind, self.world.t_s))
            self._was_docked = docked
        failed = tuple(self.world.thrusters.failed)
        if failed != self._failed_thrusters:
            names = [n for n, f in zip(self.world.thrusters.names, failed, strict=True) if f]
            self._events.append(Event(VehicleEvent.FAULT, self.world.t_s,
                                      f"thrusters failed: {', '.join(names) or 'none'}"))
            self._failed_thrusters = failed
        self._failures_seen = self.world.thrusters.failures


def make_stub_vehicle(seed: int, scenario: str | Path | Scenario | None = None,
                      perception: str = "model", **options: Any) -> StubVehicle:
    """A stub vehicle for one run: ``scenario`` is a scenario file (or a loaded :class:`Scenario`)."""
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    return StubVehicle(seed, scenario, StubOptions(perception=perception, **options))  # type: ignore[arg-type]
