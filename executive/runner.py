"""Tick a mission tree against a vehicle until it ends, and always leave the vehicle safe.

::

    mission = load_mission("missions/dock.yaml")
    runner = MissionRunner(mission, vehicle, np.random.default_rng(seed), seed=seed, simulation=vehicle)
    runner.add_observer(lambda tick: recorder.write(tick))     # optional, from outside
    result = runner.run()
    print(result.status, result.summary["sim_time_s"])

Each cycle, at mission time t: read the vehicle events of the tick (``context.events``); run the safety
watchdogs (navigation older than ``nav_max_age_s``, depth beyond ``max_depth_m``, FAULT events) — any of
them aborts with a reason; stop at the mission timeout (reason ``MISSION_TIMEOUT``); tick the tree once;
tick the cleanup branches handed over by halted ``try`` nodes; track the phases; call the observers; then,
with the simulated clock, ``simulation.advance(1 / tick_rate_hz)``. With the wall clock the runner paces
the ticks in real time instead (and still advances the simulation, if it was given one).

The runner is typed against the interfaces of :mod:`iauv.vehicles.hal`: ``vehicle`` is a
:class:`~iauv.vehicles.hal.Vehicle` (what the tree acts on, ``safe_stop()`` and ``surface()`` included);
``simulation`` an optional :class:`~iauv.vehicles.hal.SimulationControl` that it advances (required with
the simulated clock) and whose ``truth()`` goes into the summary's ``world`` when ``report_truth`` is
True (the default; for reports only, no decision uses it). The stub's simulated vehicle is both, so it is
passed twice; a real vehicle has no simulation and runs on the wall clock.

A *gate* set with :meth:`MissionRunner.set_gate` is called at the start of every cycle, before anything
else: it may hold the run there (a monitor's pause, single step and pace); mission time does not move
while it holds.

At the end, whatever happened (an exception too): a still-running tree is halted; pending cleanups are
finished for at most ``cleanup_timeout_s`` (not after a watchdog abort: the vehicle is stopped at once);
``vehicle.safe_stop()``; and on failure or timeout with ``on_failure="surface"``, ``vehicle.surface()``.
The run's blackboard namespace is then cleared.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from py_trees.behaviour import Behaviour
from py_trees.common import Status
from pydantic import Field

from iauv.behaviours.base import BehaviourFactory, MissionContext
from iauv.behaviours.record import Phase, RunReport
from iauv.errors import ConfigError
from iauv.executive.builder import BuiltTree, build_tree
from iauv.executive.model import Mission
from iauv.executive.nodes import halt
from iauv.executive.report import json_safe
from iauv.vehicles.hal import SimulationControl, Vehicle, VehicleEvent
from iauv.vehicles.layout import Strict
from iauv.yamlsrc import load_model

CONFIG_FILE = Path(__file__).parent / "config" / "runner.yaml"


class WatchdogConfig(Strict):
    nav_max_age_s: float = Field(gt=0, description="Abort when the navigation estimate is older (s).")
    max_depth_m: float = Field(gt=0, description="Abort below this depth (m, NED z).")
    abort_on_fault: bool = Field(description="Abort on a FAULT vehicle event (a lost thruster).")


class RunnerConfig(Strict):
    tick_rate_hz: float = Field(gt=0, description="Tree ticks per second of mission time (Hz).")
    timeout_s: float = Field(gt=0, description="Mission timeout (s).")
    on_failure: Literal["stop", "surface"] = Field(description="Safe action after a failure.")
    watchdogs: WatchdogConfig
    cleanup_timeout_s: float = Field(ge=0, description="Time to finish cleanups after the tree stops (s).")
    progress_interval_s: float = Field(gt=0, description="Mission time between progress lines (s).")


def load_runner_config(path: str | Path = CONFIG_FILE) -> RunnerConfig:
    return load_model(RunnerConfig, path, error=ConfigError)


@dataclass(frozen=True)
class TickInfo:
    """What an observer receives after every tick."""

    tick: int
    t_s: float
    root: Behaviour
    context: MissionContext
    phase: str | None


@dataclass
class RunResult:
    status: str                       # "SUCCESS" or "FAILURE"
    summary: dict[str, Any]
    report: RunReport = field(repr=False)

    @property
    def succeeded(self) -> bool:
        return self.status == "SUCCESS"


class _PhaseTracker:
    """Turns the status changes of ``phase:`` nodes into timeline entries."""

    def __init__(self, phases: list[tuple[Behaviour, str]], report: RunReport) -> None:
        self.phases = phases
        self.report = report
        self.last: list[Status] = [Status.INVALID] * len(phases)
        self.open: list[Phase | None] = [None] * len(phases)
        self.events: list[str] = []

    def update(self, t_s: float) -> None:
        for i, (node, name) in enumerate(self.phases):
            status, before = node.status, self.last[i]
            if status == before:
                continue
            self.last[i] = status
            if status == Status.RUNNING:
                self.open[i] = Phase(name=name, status="RUNNING", start_s=t_s)
                self.report.phases.append(self.open[i])
                self.events.append(f"phase {name} started")
            elif status in (Status.SUCCESS, Status.FAILURE):
                entry = self.open[i]
                if entry is None:   # started and finished within one tick
                    entry = Phase(name=name, status="RUNNING", start_s=t_s)
                    self.report.phases.append(entry)
                entry.status, entry.end_s = status.name, t_s
                self.open[i] = None
                self.events.append(f"phase {name} {status.name}")
            elif self.open[i] is not None:   # INVALID after RUNNING: halted
                entry = self.open[i]
                entry.status, entry.end_s = "HALTED", t_s
                self.open[i] = None
                self.events.append(f"phase {name} HALTED")

    def current(self) -> str | None:
        running = [self.phases[i][1] for i, entry in enumerate(self.open) if entry is not None]
        return running[-1] if running else None


def active_branch(root: Behaviour, depth: int = 4) -> str:
    """The names from the root to the deepest running node, the last ``depth`` of them."""
    tip = root.tip()
    names = []
    node = tip
    while node is not None:
        names.append(node.name)
        node = node.parent
    names.reverse()
    if len(names) > depth:
        names = ["...", *names[-depth:]]
    return " > ".join(names) if names else "-"


def progress_line(t_s: float, text: str) -> str:
    """A progress line: the mission time, then the text (``[   12.0 s] phase Approach``)."""
    return f"[{t_s:7.1f} s] {text}"


class MissionRunner:
    """Runs one mission on one vehicle. One runner, one run."""

    def __init__(self, mission: Mission, vehicle: Vehicle, rng: np.random.Generator, *,
                 seed: int | None = None, simulation: SimulationControl | None = None,
                 report_truth: bool = True,
                 tick_rate_hz: float | None = None, timeout_s: float | None = None,
                 on_failure: Literal["stop", "surface"] | None = None, clock: Literal["sim", "wall"] = "sim",
                 config: RunnerConfig | None = None,
                 substitutions: Mapping[str, BehaviourFactory] | None = None,
                 progress: Callable[[str], None] | None = None) -> None:
        self.config = config or load_runner_config()
        self.tick_rate_hz = float(tick_rate_hz or self.config.tick_rate_hz)
        self.timeout_s = float(timeout_s or self.config.timeout_s)
        self.on_failure = on_failure or self.config.on_failure
        if self.tick_rate_hz <= 0 or self.timeout_s <= 0:
            raise ValueError("tick_rate_hz and timeout_s must be positive")
        if self.on_failure not in ("stop", "surface") or clock not in ("sim", "wall"):
            raise ValueError("on_failure must be 'stop' or 'surface', clock 'sim' or 'wall'")
        if clock == "sim" and simulation is None:
            raise ValueError("the simulated clock needs a simulation to advance (simulation=...)")
        self.mission = mission
        self.vehicle = vehicle
        self.simulation = simulation
        self.report_truth = report_truth
        self.rng = rng
        self.seed = seed
        self.clock = clock
        self.progress = progress
        self.report = RunReport()
        self.context = MissionContext(vehicle=vehicle, rng=rng, report=self.report)
        self.tree: BuiltTree = build_tree(mission, self.context, substitutions)
        self.observers: list[Callable[[TickInfo], None]] = []
        self.gate: Callable[[float], bool] | None = None
        self._release_gate: Callable[[], None] | None = None
        self.ticks = 0
        #: True once the tree has ended and the runner halts, runs the cleanups and stops the vehicle.
        self.finishing = False
        #: Cleanup ticks run while finishing, and a limit on them set by :meth:`cut_cleanups` (None: the
        #: configured ``cleanup_timeout_s`` alone bounds them).
        self.cleanup_ticks = 0
        self.cleanup_tick_limit: int | None = None
        self._ran = False
        self._phase_lines = 0

    @property
    def root(self) -> Behaviour:
        return self.tree.root

    def add_observer(self, observer: Callable[[TickInfo], None]) -> None:
        """Call ``observer(TickInfo)`` after every tick (recorders, live displays, tests)."""
        self.observers.append(observer)

    def set_gate(self, gate: Callable[[float], bool] | None,
                 release: Callable[[], None] | None = None) -> None:
        """Call ``gate(t_s)`` at the start of every cycle; it returns once the run may go on, True if it
        held the run (then a wall-clock run restarts its pacing from now). ``release()`` lets the run
        through the gate for good: :meth:`release_gate` calls it when the run is asked to stop."""
        self.gate = gate
        self._release_gate = release

    def release_gate(self) -> None:
        """Let a held run go on to its end (a stop was asked for: a paused run must reach its next tick to
        stop there). Safe to call from a signal handler in the thread the gate holds."""
        if self._release_gate is not None:
            self._release_gate()

    # -- the loop -----------------------------------------------------------------------------------
    def run(self) -> RunResult:
        if self._ran:
            raise RuntimeError("a MissionRunner runs once; build a new one")
        self._ran = True
        wall_start = time.perf_counter()
        dt_s = 1.0 / self.tick_rate_hz
        root = self.root
        for node in root.iterate():
            node.setup()
        tracker = _PhaseTracker(self.tree.phases, self.report)
        start_s = self.context.now_s()
        next_wall = wall_start
        next_progress_s = start_s
        watchdog_abort = False
        status = Status.RUNNING
        try:
            while True:
                now_s = self.context.now_s()
                if self.gate is not None and self.gate(now_s):
                    next_wall = time.perf_counter()
                self.context.events = list(self.vehicle.events())
                reason = self._watchdogs(now_s)
                if reason is not None:
                    self.report.add_failure(node="watchdog", reason=reason[0], message=reason[1], t_s=now_s,
                                            keep=True)
                    watchdog_abort = True
                    status = Status.FAILURE
                    break
                if now_s - start_s >= self.timeout_s - 1e-9:
                    self.report.add_failure(node="runner", reason="MISSION_TIMEOUT",
                                            message=f"mission still running after {self.timeout_s:g} s",
                                            t_s=now_s, keep=True)
                    status = Status.FAILURE
                    break
                root.tick_once()
                self.ticks += 1
                self._tick_cleanups()
                tracker.update(now_s)
                if self.observers:
                    info = TickInfo(self.ticks, now_s, root, self.context, tracker.current())
                    for observer in self.observers:
                        observer(info)
                if self.progress is not None:
                    next_progress_s = self._report_progress(now_s, start_s, next_progress_s, tracker)
                else:
                    tracker.events.clear()
                if root.status in (Status.SUCCESS, Status.FAILURE):
                    status = root.status
                    break
                next_wall = self._advance(dt_s, next_wall)
        finally:
            end_s = self._finish(tracker, dt_s, watchdog_abort, status)
        if status == Status.FAILURE and not self.report.failures:
            self.report.add_failure(node=root.name, reason="FAILED",
                                    message=f"'{root.name}' returned FAILURE", t_s=end_s)
        summary = self._summary(status, start_s, end_s, wall_start)
        if self.progress is not None:
            last = self.report.last_failure
            tail = f" ({last.reason}: {last.message})" if status == Status.FAILURE and last else ""
            self.progress(progress_line(end_s - start_s, f"mission {self.mission.name}: {status.name}{tail}"))
        return RunResult(status=status.name, summary=summary, report=self.report)

    def _advance(self, dt_s: float, next_wall: float) -> float:
        if self.clock == "wall":
            next_wall += dt_s
            time.sleep(max(0.0, next_wall - time.perf_counter()))
        if self.simulation is not None:
            self.simulation.advance(dt_s)
        return next_wall

    def _tick_cleanups(self) -> None:
        for cleanup in list(self.context.cleanups):
            cleanup.tick_once()
            if cleanup.status != Status.RUNNING and cleanup in self.context.cleanups:
                self.context.cleanups.remove(cleanup)

    def _watchdogs(self, now_s: float) -> tuple[str, str] | None:
        cfg = self.config.watchdogs
        for event in self.context.events:
            if event.kind == VehicleEvent.FAULT and cfg.abort_on_fault:
                return "THRUSTER_FAULT", f"vehicle fault: {event.detail or 'unspecified'}"
        nav = self.vehicle.navigation.estimate()
        age_s = now_s - nav.t_s
        if age_s > cfg.nav_max_age_s:
            return "NAV_STALE", f"navigation is {age_s:.1f} s old (limit {cfg.nav_max_age_s:g} s)"
        depth_m = float(nav.position_m[2])
        if depth_m > cfg.max_depth_m:
            return "DEPTH_LIMIT", f"depth {depth_m:.2f} m beyond the {cfg.max_depth_m:g} m limit"
        return None

    def cut_cleanups(self) -> None:
        """Shorten the clean stop: run no more cleanup ticks than have run so far (safe to call from a
        signal handler; the vehicle is still made safe and the summary written). A replay repeats the cut
        by setting :attr:`cleanup_tick_limit` to the recorded count."""
        if self.cleanup_tick_limit is None:
            self.cleanup_tick_limit = self.cleanup_ticks

    def _cleanups_allowed(self) -> bool:
        return self.cleanup_tick_limit is None or self.cleanup_ticks < self.cleanup_tick_limit

    def _finish(self, tracker: _PhaseTracker, dt_s: float, watchdog_abort: bool, status: Status) -> float:
        """Halt, finish cleanups, make the vehicle safe. Returns the mission time at the end."""
        self.finishing = True
        try:
            if self.root.status == Status.RUNNING:
                halt(self.root)
                tracker.update(self.context.now_s())
            if watchdog_abort:
                for cleanup in self.context.cleanups:
                    halt(cleanup)
                self.context.cleanups.clear()
            deadline_s = self.context.now_s() + self.config.cleanup_timeout_s
            while (self.context.cleanups and self.context.now_s() < deadline_s - 1e-9
                   and self._cleanups_allowed()):
                self.context.events = list(self.vehicle.events())
                if self._watchdogs(self.context.now_s()) is not None:
                    break
                self._tick_cleanups()
                self.cleanup_ticks += 1
                if self.context.cleanups:
                    self._advance(dt_s, time.perf_counter())
            for cleanup in self.context.cleanups:
                halt(cleanup)
            self.context.cleanups.clear()
        finally:
            end_s = self.context.now_s()
            try:
                self.vehicle.safe_stop()
                if status != Status.SUCCESS and self.on_failure == "surface":
                    self.vehicle.surface()
            finally:
                self.context.release_blackboard()
        return end_s

    def _report_progress(self, now_s: float, start_s: float, next_s: float, tracker: _PhaseTracker) -> float:
        periodic = now_s >= next_s - 1e-9
        if periodic:
            self._phase_lines = 0
        for event in tracker.events:  # at most three phase lines per progress interval
            if self._phase_lines < 3:
                self.progress(progress_line(now_s - start_s, event))
            self._phase_lines += 1
        tracker.events.clear()
        if periodic and self.root.status == Status.RUNNING:
            phase = tracker.current() or "-"
            self.progress(progress_line(now_s - start_s, f"phase {phase} | {active_branch(self.root)}"))
            next_s += self.config.progress_interval_s * max(1, int((now_s - next_s)
                                                                   // self.config.progress_interval_s) + 1)
        return next_s

    def _summary(self, status: Status, start_s: float, end_s: float, wall_start: float) -> dict[str, Any]:
        world = self.simulation.truth() if self.simulation is not None and self.report_truth else {}
        report = self.report.as_dict()
        return json_safe({
            "mission": self.mission.name,
            "status": status.name,
            "seed": self.seed,
            "sim_time_s": end_s - start_s,
            "wall_time_s": time.perf_counter() - wall_start,
            "ticks": self.ticks,
            "phases": report["phases"],
            "dockings": report["dockings"],
            "arm_waypoints": report["arm_waypoints"],
            "failures": report["failures"],
            **({"failures_dropped": report["failures_dropped"]} if "failures_dropped" in report else {}),
            "world": world,
        })
