"""Observers of a run that measure against the simulator's truth, for reports only.

Behaviours decide on what the vehicle senses; how well they did is measured here, from outside the tree,
through the simulation's :class:`iauv.vehicles.hal.SimulationControl`. An observer is attached to a
:class:`iauv.executive.runner.MissionRunner` with ``runner.add_observer(observer)`` and is called after
every tick.

:class:`HomingErrorObserver` measures the homing error of every docking attempt (paper sec. VIII: the
precision of the homing, sigma 2-4 cm and 0.76 deg): when a ``home`` node turns SUCCESS, the true pose of
the vehicle in the panel frame P is sampled from ``truth()`` (in the same tick, before the simulation
advances) and written into the report's open docking as its :class:`iauv.executive.report.HomingError`
(x into the panel, relative to the node's ``standoff_m``), which the run summary's ``dockings`` carries.

    runner = MissionRunner(mission, vehicle, rng, seed=seed, simulation=vehicle)
    runner.add_observer(HomingErrorObserver(vehicle))

:class:`ArmWaypointObserver` measures the arm's true waypoint error (paper sec. VII: 2 mm mean between the
estimate and the waypoint): for every waypoint an arm behaviour has recorded in the report this tick
(``arm_waypoints``), the true tool point in the stereo camera's frame is sampled from ``truth()`` and its
distance to the waypoint in that frame written as the entry's ``true_error_m``.
"""

from __future__ import annotations

import math

from py_trees.behaviour import Behaviour
from py_trees.common import Status

from iauv.behaviours.docking import Home
from iauv.behaviours.record import HomingError
from iauv.executive.runner import TickInfo
from iauv.vehicles.hal import SimulationControl


class HomingErrorObserver:
    """Writes the true homing error into the report when a ``home`` node succeeds (module docstring)."""

    def __init__(self, simulation: SimulationControl) -> None:
        self.simulation = simulation
        self._last: dict[int, Status] = {}
        self._homes: list[Home] | None = None
        self._root: Behaviour | None = None
        self.samples: list[HomingError] = []

    def __call__(self, tick: TickInfo) -> None:
        if self._homes is None or tick.root is not self._root:
            self._root = tick.root
            self._homes = [node for node in tick.root.iterate() if isinstance(node, Home)]
        for node in self._homes:
            before = self._last.get(id(node), Status.INVALID)
            status = node.status
            self._last[id(node)] = status
            if status == Status.SUCCESS and before != Status.SUCCESS:
                self._record(tick, node)

    def _record(self, tick: TickInfo, node: Home) -> None:
        in_panel = self.simulation.truth()["vehicle"]["in_panel"]
        p = in_panel["position_m"]
        error = HomingError(x_m=float(p[0] + node.params.standoff_m), y_m=float(p[1]), z_m=float(p[2]),
                            yaw_rad=float(in_panel["yaw_rad"]))
        self.samples.append(error)
        report = tick.context.report
        if report.dockings and report.dockings[-1].end_s is None:
            report.dockings[-1].homing_error = error


class ArmWaypointObserver:
    """Writes the true error of each reached arm waypoint into the report (module docstring)."""

    def __init__(self, simulation: SimulationControl) -> None:
        self.simulation = simulation
        self._seen = 0

    def __call__(self, tick: TickInfo) -> None:
        waypoints = tick.context.report.arm_waypoints
        if len(waypoints) <= self._seen:
            return
        tool_in_camera_m = self.simulation.truth()["arm"]["tool_in_camera_m"]
        for waypoint in waypoints[self._seen:]:
            waypoint.true_error_m = math.dist(tool_in_camera_m, waypoint.target_camera_m)
        self._seen = len(waypoints)
