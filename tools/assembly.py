"""Run assembly: the one place where a run is built from what a user asks for.

A run is a mission, a scenario, a seed, a perception mode, mission-parameter overrides and whether it is
recorded. Every command and test that runs a mission builds it here (``iauv run``, the recorder, replay,
campaigns in local processes or on Dask, the pytest plugin, the tests' helpers), so they cannot drift
apart::

    run = assemble(RunSpec("missions/dock.yaml", scenario="tank_current.yaml", seed=3,
                           perception="model", log_path="dock.mcap"))
    result = run.run(handle_signals=True)
    print(result.status, result.summary["failures"])

What :func:`assemble` does, in this order:

1. loads the mission (with the overrides) and the scenario, unless already loaded objects are given;
2. builds the vehicle from ``(seed, scenario, perception, **vehicle_options)`` with the stub vehicle's
   factory (or the one given: tests, another vehicle), unless a ready vehicle is handed in (replay);
3. derives the run's generator ``numpy.random.default_rng([seed, 1])`` (independent of the vehicle's
   own streams), unless one is handed in (replay restores the recorded one);
4. when recorded, wraps the vehicle in the recording proxy, so everything the tree reads and sends is
   captured at the interface;
5. builds the :class:`iauv.executive.runner.MissionRunner`;
6. attaches a :class:`iauv.tools.faults.FaultInjector` with every node-triggered fault of the scenario
   (``when: {node_started: ...}``) and the faults given in code (time-triggered faults, ``at_s``, are
   fired by the simulation itself), and, on a simulation, the
   :class:`iauv.tools.observers.HomingErrorObserver` and ``ArmWaypointObserver`` that measure the true
   homing and arm waypoint errors for the report;
7. when recorded, attaches the :class:`iauv.tools.recorder.Recorder` (to ``log_path`` if given, and in
   memory when ``keep_trace``) and, when there is a log or a live server, the Foxglove channels
   (:mod:`iauv.tools.foxglove_channels`, :mod:`iauv.tools.live`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from iauv.behaviours.base import BehaviourFactory
from iauv.errors import CommandLineError
from iauv.executive.loader import load_mission
from iauv.executive.model import Mission
from iauv.executive.runner import MissionRunner, RunnerConfig
from iauv.tools.faults import FaultInjector
from iauv.tools.foxglove_channels import ChannelSink, FoxgloveChannels, FoxgloveOptions
from iauv.tools.live import LogMirror
from iauv.tools.observers import ArmWaypointObserver, HomingErrorObserver
from iauv.tools.recorder import (
    McapSink,
    Recorder,
    RecordingVehicle,
    generator_state,
    run_metadata,
    stop_on_signals,
)
from iauv.tools.simulated import make_stub_vehicle
from iauv.tools.stopping import CleanStop, RunInterrupted, interrupted_result
from iauv.vehicles.hal import SimulationControl
from iauv.vehicles.stub.scenario import Fault, Scenario, load_scenario

#: ``factory(seed, scenario, perception=..., **vehicle_options)`` -> a vehicle (the stub's by default).
VehicleFactory = Callable[..., Any]

PERCEPTION_MODES = ("images", "model")


@dataclass(frozen=True)
class RunSpec:
    """What a user asks for. ``mission`` and ``scenario`` are files or already loaded objects."""

    mission: str | Path | Mission
    scenario: str | Path | Scenario | None = None
    seed: int = 0
    perception: str = "images"
    overrides: Mapping[str, Any] | None = None
    log_path: str | Path | None = None       # write an MCAP log here (recording on)
    keep_trace: bool = False                  # keep the recorded trace in memory (recording on)
    timeout_s: float | None = None
    on_failure: str | None = None
    tick_rate_hz: float | None = None
    runner_config: RunnerConfig | None = None
    substitutions: Mapping[str, BehaviourFactory] | None = None
    faults: Sequence[Fault] = ()              # faults added from code, on top of the scenario's
    foxglove: FoxgloveOptions | None = None   # the Foxglove channels' options (images, rates)
    live: Sequence[ChannelSink] = ()          # live servers the recorded channels are streamed to
    vehicle_options: Mapping[str, Any] = field(default_factory=dict)
    progress: Callable[[str], None] | None = None

    @property
    def recorded(self) -> bool:
        return self.log_path is not None or self.keep_trace or bool(self.live)


@dataclass
class Run:
    """An assembled run, ready for :meth:`run`. ``vehicle`` is the vehicle as built (the stub: also the
    simulation control, for truth in reports and tests); ``runner.vehicle`` is what the tree sees (the
    recording proxy when recorded)."""

    spec: RunSpec
    mission: Mission
    scenario: Scenario | None
    vehicle: Any
    runner: MissionRunner
    injector: FaultInjector
    recorder: Recorder | None = None
    result: Any = None

    def inject(self, kind: str, params: Mapping[str, Any] | None = None, **when: Any) -> Fault:
        """Schedule a fault before :meth:`run` (see :meth:`iauv.tools.faults.FaultInjector.inject`)."""
        return self.injector.inject(kind, params, **when)

    def run(self, *, handle_signals: bool = False, on_start: Callable[[], None] | None = None) -> Any:
        """Run to the end. With ``handle_signals``, SIGINT/SIGTERM stop the run cleanly at a tick boundary
        (the result is then ``INTERRUPTED``; a further signal shortens the clean stop, :mod:`iauv.tools.
        stopping`). A recorded run always closes its log, also when the run raises. ``on_start`` is called
        once the run is ready to go (signals handled, log header written), just before the first tick."""
        start = on_start or (lambda: None)
        recorder = self.recorder
        if recorder is None:
            if not handle_signals:
                start()
                self.result = self.runner.run()
                return self.result
            stop = CleanStop(self.runner)     # SIGINT/SIGTERM stop the run cleanly (tools/stopping.py)
            self.runner.add_observer(stop)
            with stop.signals():
                start()
                self.result = stop.run()
            return self.result
        recorder.metadata["faults"] = [f.describe() for f in self.injector.pending]
        recorder.write_header()
        ctx = stop_on_signals(recorder) if handle_signals else contextlib.nullcontext()
        result: Any = None
        try:
            with ctx:
                start()
                try:
                    result = self.runner.run()
                except RunInterrupted as exc:
                    result = interrupted_result(self.runner, self.vehicle, str(exc))
        finally:
            recorder.close(result, status=None if result is not None else "ERROR")
        self.result = result
        return result

    @property
    def trace(self) -> Any:
        """The recorded trace (kept in memory with ``keep_trace``)."""
        if self.recorder is None:
            raise RuntimeError("the run is not recorded (give RunSpec a log_path or keep_trace=True)")
        return self.recorder.trace


def load_run_scenario(scenario: str | Path | Scenario | None) -> Scenario | None:
    """The scenario of a run: loaded from its file, or as given."""
    if scenario is None or isinstance(scenario, Scenario):
        return scenario
    if not Path(scenario).is_file():
        raise CommandLineError(f"--scenario: no such file '{scenario}'")
    return load_scenario(scenario)


def assemble(spec: RunSpec, *, vehicle: Any = None, vehicle_factory: VehicleFactory | None = None,
             rng: np.random.Generator | None = None, simulated: bool = True, report_truth: bool = True,
             simulation_for: Callable[[Any], SimulationControl] | None = None,
             metadata: Mapping[str, Any] | None = None, on_segment: Callable[[], None] | None = None) -> Run:
    """Build the run ``spec`` describes (see the module docstring).

    ``vehicle``: a ready vehicle (replay serves recorded inputs); ``vehicle_factory``: how to build one
    (default: the stub vehicle). ``rng``: the run generator (default ``default_rng([seed, 1])``).
    ``simulated``: the vehicle is also the simulation the runner advances between ticks (the stub, a
    replay); else the runner runs on the wall clock. ``simulation_for``: what the runner advances instead,
    made from the vehicle (a ROS vehicle's ROS time, ``iauv.tools.ros_run``). ``report_truth``: the
    summary's ``world`` is the simulation's truth, and observers measure the true homing and arm waypoint
    errors (a replay and a ROS vehicle have no truth). ``metadata``, ``on_segment``: the recorder's header and
    per-segment hook, for replay.
    """
    if spec.perception not in PERCEPTION_MODES:
        raise CommandLineError(f"perception mode must be one of {', '.join(PERCEPTION_MODES)}, "
                               f"got '{spec.perception}'")
    if spec.log_path is not None and not Path(spec.log_path).parent.is_dir():
        raise CommandLineError(f"--log: no such directory '{Path(spec.log_path).parent}'")
    mission = spec.mission
    if not isinstance(mission, Mission):
        mission = load_mission(mission, overrides=dict(spec.overrides) if spec.overrides else None)
    elif spec.overrides:
        mission = load_mission(mission.file, overrides={**mission.parameters, **spec.overrides})
    scenario = load_run_scenario(spec.scenario)
    if vehicle is None:
        factory = vehicle_factory or make_stub_vehicle
        vehicle = factory(spec.seed, scenario if scenario is not None else spec.scenario,
                          perception=spec.perception, **dict(spec.vehicle_options))
    if rng is None:
        rng = np.random.default_rng([spec.seed, 1])
    rng_state = generator_state(rng)
    seen = RecordingVehicle(vehicle) if spec.recorded else vehicle
    if simulation_for is not None:
        simulation: SimulationControl | None = simulation_for(seen)
    else:
        simulation = seen if simulated else None
    runner = MissionRunner(mission, seen, rng, seed=spec.seed, tick_rate_hz=spec.tick_rate_hz,
                           timeout_s=spec.timeout_s, on_failure=spec.on_failure,  # type: ignore[arg-type]
                           config=spec.runner_config, substitutions=spec.substitutions,
                           progress=spec.progress, simulation=simulation,
                           clock="sim" if simulation is not None else "wall", report_truth=report_truth)
    triggered = tuple(scenario.triggered_faults) if scenario is not None else ()
    injector = FaultInjector(seen, [*triggered, *spec.faults], runner=runner)
    runner.add_observer(injector)
    if simulation is seen and report_truth:   # true errors for the report (homing, arm waypoints)
        runner.add_observer(HomingErrorObserver(vehicle))
        runner.add_observer(ArmWaypointObserver(vehicle))
    recorder = None
    if spec.recorded:
        if metadata is None:
            scenario_path = spec.scenario if isinstance(spec.scenario, (str, Path)) else None
            metadata = run_metadata(mission, runner, seed=spec.seed, rng_state=rng_state,
                                    scenario_path=scenario_path, scenario=scenario,
                                    options={"perception": spec.perception},
                                    substitutions=spec.substitutions)
        sink = None
        if spec.log_path is not None:
            try:
                sink = McapSink(spec.log_path)
            except OSError as exc:
                raise CommandLineError(f"--log: cannot write '{spec.log_path}': "
                                       f"{exc.strerror or exc}") from None
        recorder = Recorder(runner, seen, sink=sink, metadata=metadata, keep=spec.keep_trace,
                            on_segment=on_segment)
        runner.add_observer(recorder)
        # The Foxglove channels (tools/foxglove_channels.py) go to the log and to the live servers, if any.
        if spec.live:
            recorder.listeners.append(LogMirror(recorder.tree, spec.live))
        sinks = [s for s in (sink, *spec.live) if s is not None]
        if sinks:
            recorder.listeners.append(FoxgloveChannels(
                recorder.tree, seen, sinks, spec.foxglove, phases=lambda: runner.report.phases,
                perception=spec.perception))
    return Run(spec=spec, mission=mission, scenario=scenario, vehicle=vehicle, runner=runner,
               injector=injector, recorder=recorder)
