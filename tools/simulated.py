"""A simulated vehicle for one run: the stub's devices with the vehicle stack on top.

:func:`make_stub_vehicle` composes :class:`iauv.vehicles.stub.devices.StubDevices` (the simulated world,
sensors, cameras, thrusters, arm) with :class:`iauv.stack.vehicle.VehicleStack` (the vehicle's software)
into one :class:`SimulatedVehicle`, which is both:

- the behaviour-side :class:`iauv.vehicles.hal.Vehicle` (``clock``, ``navigation``, ``perception``,
  ``motion``, ``arm``, ``events()``, ``docked()``, ``safe_stop()``, ``surface()``: the stack's), and
- the :class:`iauv.vehicles.hal.SimulationControl` the runner and the tooling use (``advance(dt_s)``,
  ``truth()``, ``inject(fault)``, ``clear(fault)``).

One physics step of :meth:`SimulatedVehicle.advance` is, in this order: the stack's ``act()`` (controller
update when due, the arm's request to the drivers), the devices' ``step()`` (the intervention objects and
the arm, then the world and its sensors), the active ``detection_dropout`` faults into the stack's fault
hook, and the stack's ``sense()`` (navigation readings into the filter, the detectors due, the events).

The filter starts from an acoustic position fix of the stub (``nav_init_std_m``, default 0.3 m per axis,
as after a USBL fix before the dive). All randomness comes from the run's seed (``StubDevices``).

    vehicle = make_stub_vehicle(seed=1, scenario="vehicles/stub/scenarios/tank_current.yaml")
    vehicle.motion.request(MotionRequest(...))
    vehicle.advance(0.1)
    vehicle.truth()["vehicle"]["position_m"]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from iauv.errors import CommandLineError
from iauv.estimators.config import load_ekf_config
from iauv.stack.config import load_stack_config
from iauv.stack.perception import PERCEPTION_MODES, PerceptionMode
from iauv.stack.vehicle import VehicleDescription, VehicleStack
from iauv.vehicles.arm_kinematics import load_arm_config
from iauv.vehicles.hal import Event
from iauv.vehicles.stub.config import StubConfig
from iauv.vehicles.stub.devices import StubDevices
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import Scenario, load_scenario


@dataclass(frozen=True)
class SimulatedOptions:
    """Run options of a simulated vehicle that are not physics (those live in the configuration files)."""

    perception: PerceptionMode = "model"
    control_rate_hz: float | None = None      # None: stack/stack.yaml's
    nav_init_std_m: float = 0.3               # the initial acoustic fix's error per axis (m)
    request_expiry_s: float | None = None     # the arm's request expiry; None: stack/stack.yaml's
    ekf_implementation: str | None = None     # "kernels" or "filterpy"; None: estimators/ekf.yaml's


class SimulatedVehicle:
    """The stub's devices and the vehicle stack as one vehicle (see the module docstring)."""

    def __init__(self, seed: int, scenario: Scenario | None = None, options: SimulatedOptions | None = None,
                 *, config: StubConfig | None = None, start: RigidBodyState | None = None) -> None:
        self.options = options or SimulatedOptions()
        if self.options.perception not in PERCEPTION_MODES:
            raise CommandLineError(f"perception mode must be one of {', '.join(PERCEPTION_MODES)}, "
                                   f"got '{self.options.perception}'")
        self.devices = StubDevices(seed, scenario, config=config, start=start)
        self.seed = self.devices.seed
        self.scenario = self.devices.scenario
        self.config = self.devices.config
        self.dt_s = self.devices.dt_s
        stack_config = load_stack_config()
        overrides = (("control_rate_hz", self.options.control_rate_hz),
                     ("arm_request_expiry_s", self.options.request_expiry_s))
        updates = {k: v for k, v in overrides if v is not None}
        if updates:
            stack_config = stack_config.model_copy(update=updates)
        description = VehicleDescription(params=self.config.params, layout=self.config.layout,
                                         panel=self.config.panel, arm=load_arm_config(),
                                         cameras=self.devices.cameras)
        ekf_config = load_ekf_config()
        if self.options.ekf_implementation is not None:
            ekf_config = ekf_config.model_copy(update={"implementation": self.options.ekf_implementation})
        std = self.options.nav_init_std_m
        self.stack = VehicleStack(self.devices, description, perception=self.options.perception,
                                  initial_position_m=self.devices.position_fix(std),
                                  initial_position_std_m=std, config=stack_config, ekf_config=ekf_config)
        self._faults_seen = self.devices.fault_changes()
        self.stack.perception.dropped_detectors = self.devices.dropped_detectors()   # faults from t = 0
        # The behaviour side is the stack's.
        self.clock = self.stack.clock
        self.navigation = self.stack.navigation
        self.perception = self.stack.perception
        self.motion = self.stack.motion
        self.arm = self.stack.arm

    # -- the parts, for tests and reports
    @property
    def world(self) -> Any:
        return self.devices.world

    @property
    def intervention(self) -> Any:
        return self.devices.intervention

    @property
    def controller(self) -> Any:
        return self.stack.controller

    @property
    def perception_stats(self) -> Any:
        return self.stack.perception.stats

    # -- iauv.vehicles.hal.Vehicle
    def now_s(self) -> float:
        return self.devices.now_s()

    def events(self) -> list[Event]:
        return self.stack.events()

    def docked(self) -> bool:
        return self.stack.docked()

    def safe_stop(self) -> None:
        self.stack.safe_stop()

    def surface(self) -> None:
        self.stack.surface()

    # -- iauv.vehicles.hal.SimulationControl
    def advance(self, dt_s: float) -> None:
        """Advance the simulation by ``dt_s`` in fixed physics steps."""
        stack, devices = self.stack, self.devices
        n = max(1, int(round(dt_s / self.dt_s)))
        for _ in range(n):
            stack.act()
            devices.step()
            if devices.fault_changes() != self._faults_seen:
                self._faults_seen = devices.fault_changes()
                stack.perception.dropped_detectors = devices.dropped_detectors()
            stack.sense()

    def inject(self, fault: Any) -> None:
        """Inject a scenario fault now (the executive's node-triggered faults, tests)."""
        self.devices.inject(fault)

    def clear(self, fault: Any) -> None:
        self.devices.clear(fault)

    def truth(self) -> dict[str, Any]:
        """The true world (the devices' truth), with the navigation's error against it and the arm's
        estimates beside the true joints, for summaries and tests."""
        truth = self.devices.truth()
        ekf = self.stack.navigation.ekf
        arm_truth = truth.pop("arm")
        valve, connector = truth.pop("valve"), truth.pop("connector")
        truth["navigation"] = {
            "mapped": bool(ekf.mapped),
            "position_error_m": (ekf.x[0:3, 0] - np.asarray(truth["vehicle"]["position_m"])).tolist(),
        }
        # The estimate from the last encoder reading taken: truth() must not take a reading itself, which
        # would draw encoder noise and make a recorded run (truth sampled every second) differ from the
        # same run unrecorded.
        arm = self.stack.arm
        q_est = arm.joint_estimate(np.asarray(self.devices.intervention.last_reading.hall_counts_rad,
                                              dtype=float))
        truth["valve"], truth["connector"] = valve, connector
        truth["arm"] = {
            "q_true_rad": arm_truth["q_true_rad"],
            "q_estimated_rad": np.asarray(q_est).tolist(),
            "initialised": arm.initialised,
            "jaw_closed": arm_truth["jaw_closed"],
            "tool_position_m": arm_truth["tool_position_m"],
            "tool_in_panel_m": arm_truth["tool_in_panel_m"],
            "tool_estimated_m": arm.kin.fk(q_est)[:3, 3].tolist(),
            "servo_updates": arm.servo_updates,
        }
        return truth


def make_stub_vehicle(seed: int, scenario: str | Path | Scenario | None = None,
                      perception: str = "model", **options: Any) -> SimulatedVehicle:
    """A simulated vehicle for one run: ``scenario`` is a scenario file (or a loaded :class:`Scenario`);
    ``options`` are :class:`SimulatedOptions` fields."""
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    return SimulatedVehicle(seed, scenario, SimulatedOptions(perception=perception, **options))  # type: ignore[arg-type]
