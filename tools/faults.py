"""Fault injection during a run: the scenario's node-triggered faults and faults added from code.

The world fires a scenario's time-based faults (``at_s``) by itself. The faults that wait for the tree,
``when: {node_started: NAME, after_s: X}``, are fired by a :class:`FaultInjector`, a runner observer that
watches node status changes::

    injector = FaultInjector(vehicle, scenario.triggered_faults, runner=runner)
    injector.inject("camera_blackout", {"camera": "front"}, when_node_started="Homing", after_s=2.0,
                    duration_s=3.0)
    injector.inject("sensor_dropout", {"sensor": "dvl"}, at_s=10.0)
    runner.add_observer(injector)

Kinds (``vehicles.stub.scenario.FAULT_KINDS``; the stub world implements them, ``docs/scenarios.md``):
camera blackout (``camera_blackout``), detection dropout (``detection_dropout``), DVL dropout
(``sensor_dropout`` with ``sensor: dvl``), depth spike, thruster failure, current gust, valve stuck,
panel moved, arm joint stuck. :data:`ALIASES` gives shorter names for the common ones (``dvl_dropout``...).

Semantics (simplified, stated plainly): ``NAME`` matches a node's name or a ``phase:`` name; the fault is
fired once, on the node's first start (the tick in which it becomes RUNNING, or finishes in the tick it
started), ``after_s`` seconds of mission time later, checked after every tick, so it takes effect from
the next physics step. Faults given ``at_s`` here (from code) fire after the first tick at or past
``at_s`` on the vehicle's clock. ``duration_s`` (None: until the run ends) is counted by the world.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from py_trees.behaviour import Behaviour
from py_trees.common import Status

from iauv.errors import ScenarioError
from iauv.vehicles.stub.scenario import FAULT_KINDS, Fault

#: Short names accepted by :meth:`FaultInjector.inject`: kind and the parameters they imply.
ALIASES: dict[str, tuple[str, dict[str, Any]]] = {
    "dvl_dropout": ("sensor_dropout", {"sensor": "dvl"}),
    "ahrs_dropout": ("sensor_dropout", {"sensor": "ahrs"}),
    "depth_dropout": ("sensor_dropout", {"sensor": "depth"}),
    "gps_dropout": ("sensor_dropout", {"sensor": "gps"}),
    "front_camera_blackout": ("camera_blackout", {"camera": "front"}),
    "stereo_camera_blackout": ("camera_blackout", {"camera": "stereo"}),
}

_EPS_S = 1e-9


def make_fault(kind: str, params: Mapping[str, Any] | None = None, *, at_s: float | None = None,
               when_node_started: str | None = None, after_s: float = 0.0,
               duration_s: float | None = None) -> Fault:
    """Build a validated fault; exactly one of ``at_s`` and ``when_node_started``. Raises ScenarioError."""
    if (at_s is None) == (when_node_started is None):
        raise ScenarioError("a fault needs exactly one of 'at_s' or 'when_node_started'")
    if after_s < 0 or (at_s is not None and at_s < 0):
        raise ScenarioError("fault times must be >= 0 s")
    if duration_s is not None and not duration_s > 0:
        raise ScenarioError("a fault's duration_s must be > 0 s")
    if kind in ALIASES:
        kind, implied = ALIASES[kind]
        params = {**implied, **dict(params or {})}
    if kind not in FAULT_KINDS:
        raise ScenarioError(f"unknown fault kind '{kind}'; expected one of "
                            f"{', '.join([*FAULT_KINDS, *ALIASES])}")
    if kind == "current_gust" and duration_s is None:
        raise ScenarioError("current_gust needs 'duration_s'")
    return Fault.make(kind, dict(params or {}), at_s=at_s, duration_s=duration_s,
                      node_started=when_node_started, after_s=after_s)


@dataclass
class _Watch:
    fault: Fault
    nodes: list[Behaviour]
    started_s: float | None = None


class FaultInjector:
    """A runner observer that fires faults when nodes start (or at a time); see the module docstring.

    ``vehicle`` needs ``inject(fault)`` (the stub vehicle, or a recording proxy of it). ``runner`` (a
    :class:`executive.runner.MissionRunner`) lets ``NAME`` match phase names and lets unknown names be
    reported before the run; without it nodes are matched by name on the first tick.
    """

    def __init__(self, vehicle: Any, faults: Iterable[Fault] = (), *, runner: Any = None) -> None:
        self.vehicle = vehicle
        self.pending: list[Fault] = []
        self.fired: list[tuple[float, Fault]] = []
        self._watches: list[_Watch] | None = None
        self._root: Behaviour | None = None
        self._phases: list[tuple[Behaviour, str]] = []
        if runner is not None:
            self.attach(runner)
        for fault in faults:
            self.add(fault)

    def attach(self, runner: Any) -> None:
        """Resolve node names against ``runner``'s tree (its phases included)."""
        self._root = runner.root
        self._phases = list(runner.tree.phases)
        for fault in self.pending:
            self._nodes_for(fault)

    def add(self, fault: Fault) -> Fault:
        if fault.at_s is None and fault.node_started is None:
            raise ScenarioError(f"fault '{fault.kind}' has neither 'at_s' nor 'when'")
        if self._watches is not None:
            raise RuntimeError("faults must be added before the run starts")
        if self._root is not None and fault.node_started is not None:
            self._nodes_for(fault)
        self.pending.append(fault)
        return fault

    def inject(self, kind: str, params: Mapping[str, Any] | None = None, *, at_s: float | None = None,
               when_node_started: str | None = None, after_s: float = 0.0,
               duration_s: float | None = None) -> Fault:
        """Schedule a fault: ``inject("camera_blackout", {"camera": "front"}, when_node_started="Homing",
        after_s=1.0, duration_s=4.0)`` or ``inject("dvl_dropout", at_s=12.0)``."""
        return self.add(make_fault(kind, params, at_s=at_s, when_node_started=when_node_started,
                                   after_s=after_s, duration_s=duration_s))

    # -- observer ----------------------------------------------------------------------------------------
    def _nodes_for(self, fault: Fault) -> list[Behaviour]:
        if fault.node_started is None:
            return []
        assert self._root is not None
        name = fault.node_started
        nodes = [node for node, phase in self._phases if phase == name]
        nodes += [n for n in self._root.iterate() if n.name == name and n not in nodes]
        if not nodes:
            where = fault.where()
            raise ScenarioError(f"{'faults.' + str(fault.index) + ' ' if where else ''}({fault.kind}): "
                                f"when.node_started '{name}' names no node or phase of the mission",
                                file=fault.file, line=fault.line, column=fault.column)
        return nodes

    def __call__(self, info: Any) -> None:
        if self._watches is None:
            if self._root is None:
                self._root = info.root
            self._watches = [_Watch(f, self._nodes_for(f)) for f in self.pending]
            self._last = {id(n): Status.INVALID for w in self._watches for n in w.nodes}
        now_s = float(info.t_s)
        remaining = []
        for watch in self._watches:
            fault = watch.fault
            if fault.at_s is not None:
                due = now_s >= fault.at_s - _EPS_S
            else:
                if watch.started_s is None and any(self._started(n) for n in watch.nodes):
                    watch.started_s = now_s
                due = watch.started_s is not None and now_s >= watch.started_s + fault.after_s - _EPS_S
            if due:
                self.vehicle.inject(fault)
                self.fired.append((now_s, fault))
            else:
                remaining.append(watch)
        for watch in self._watches:
            for node in watch.nodes:
                self._last[id(node)] = node.status
        self._watches = remaining

    def _started(self, node: Behaviour) -> bool:
        before, now = self._last.get(id(node), Status.INVALID), node.status
        if now == Status.RUNNING:
            return before != Status.RUNNING
        return now in (Status.SUCCESS, Status.FAILURE) and before == Status.INVALID
