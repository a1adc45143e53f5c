"""The live side of the monitor: a runner observer that turns ticks into frames, and a gate that pauses,
resumes and single-steps the run.

::

    control = RunControl(paused=False)
    live = LiveMonitor(runner, vehicle, control)      # vehicle: the device itself, not a recording proxy
    runner.add_observer(live)
    runner.set_gate(control, release=control.close)   # a stop asked for lets a paused run go on
    with MonitorServer(live, port=0) as server:       # iauv.tools.monitor.server
        print(server.url)
        result = runner.run()
        live.finish(result)

The observer works from outside the tree: after each tick it reads every node's status (pre-order), the
running path from the root (``root.tip()``), the report's failures and the run's blackboard namespace. It
costs nothing while no page is connected (one attribute test per tick), and while pages are connected it
builds at most ``frame_rate_hz`` frames per second of wall time (every tick while paused or stepping, and
the tick in which the root ends), so the page follows the run without slowing it down; a page that
connects between frames is sent a frame built at once from the tree.

:class:`RunControl` is the runner's gate (``MissionRunner.set_gate``): while paused it holds the runner at
the start of its next cycle, before the events are read, so simulated time stops; ``step`` lets exactly one
cycle (one tick and its ``advance``) through; ``speed`` paces the run to that many mission seconds per
second of wall time (``iauv run --monitor`` starts at 1, real time, so a person can follow it; the page
offers faster and "as fast as it can"). Unpaced and unpaused it costs one attribute test per cycle.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import py_trees
from py_trees.common import Status

from iauv.executive.display import describe_nodes, preorder
from iauv.executive.report import json_safe
from iauv.tools.arguments import MAX_TIME_FACTOR, MIN_TIME_FACTOR
from iauv.tools.monitor.frames import place_failures, pose_2d, truth_view
from iauv.tools.monitor.hub import Hub
from iauv.tools.recorder import node_paths

_ENDED = (Status.SUCCESS, Status.FAILURE)


class RunControl:
    """Pause, resume, step and pace a running mission from another thread (the monitor's page).

    ``speed``: mission seconds per second of wall time the run may go at (None: as fast as it can).
    """

    def __init__(self, *, paused: bool = False, speed: float | None = None) -> None:
        self._cond = threading.Condition()
        self.paused = paused
        self.speed = speed
        self._steps = 0
        self._held_at_s: float | None = None     # the mission time at which the runner is held, if it is
        self._closed = False
        self._origin: tuple[float, float] | None = None   # (wall s, mission s) the pacing counts from

    def __call__(self, t_s: float) -> bool:
        if not self.paused and self.speed is None:     # the path of every tick of an unwatched run
            return False
        held = False
        with self._cond:
            while self.paused and self._steps == 0 and not self._closed:
                self._held_at_s = t_s
                held = True
                self._cond.notify_all()
                self._cond.wait()
            if self.paused and self._steps > 0:
                self._steps -= 1
            self._held_at_s = None
            self._cond.notify_all()
            if held or self.paused:
                self._origin = None
            while self.speed is not None and not self.paused and not self._closed:
                if self._origin is None:
                    self._origin = (time.perf_counter(), t_s)
                wall0, t0 = self._origin
                wait_s = wall0 + (t_s - t0) / self.speed - time.perf_counter()
                if wait_s <= 0:
                    break
                self._cond.wait(wait_s)      # woken early by a pause, a new speed or the end
        return held

    def set_speed(self, speed: float | None) -> None:
        if speed is not None and not MIN_TIME_FACTOR <= speed <= MAX_TIME_FACTOR:
            raise ValueError(f"invalid speed {speed!r}: expected mission seconds per second in "
                             f"[{MIN_TIME_FACTOR:g}, {MAX_TIME_FACTOR:g}]")
        with self._cond:
            self.speed = speed
            self._origin = None
            self._cond.notify_all()

    @property
    def held_at_s(self) -> float | None:
        return self._held_at_s

    def pause(self, timeout_s: float = 30.0) -> float | None:
        """Hold the run at its next cycle; returns the mission time it is held at (None if the run did
        not reach the gate within ``timeout_s`` of wall time, e.g. it has ended)."""
        with self._cond:
            self.paused = True
            self._steps = 0
            self._cond.wait_for(lambda: self._held_at_s is not None or self._closed, timeout_s)
            return self._held_at_s

    def step(self, timeout_s: float = 30.0) -> float | None:
        """Let one cycle through (pausing first if needed); returns the mission time held at afterwards."""
        with self._cond:
            if not self.paused:
                self.paused = True
                self._cond.wait_for(lambda: self._held_at_s is not None or self._closed, timeout_s)
            before = self._held_at_s
            self._steps += 1
            self._cond.notify_all()
            self._cond.wait_for(lambda: self._closed or (self._steps == 0 and self._held_at_s is not None
                                                         and self._held_at_s != before), timeout_s)
            return self._held_at_s

    def resume(self) -> None:
        with self._cond:
            self.paused = False
            self._steps = 0
            self._cond.notify_all()

    def close(self) -> None:
        """Release the runner for good (the run is ending, or the monitor is going away)."""
        with self._cond:
            self._closed = True
            self.paused = False
            self._cond.notify_all()


class LiveMonitor:
    """The runner observer behind the live page (see the module docstring)."""

    mode = "live"

    def __init__(self, runner: Any, vehicle: Any = None, control: RunControl | None = None, *,
                 frame_rate_hz: float = 5.0) -> None:
        self.runner = runner
        self.vehicle = vehicle
        self.control = control
        self.hub = Hub()
        self.frame_period_s = 1.0 / frame_rate_hz
        self.nodes = preorder(runner.root)
        self.entries = describe_nodes(runner.tree)
        for entry, path in zip(self.entries, node_paths(self.nodes), strict=True):
            entry["path"] = path
        self.names = [n.name for n in self.nodes]
        self._index = {id(n): i for i, n in enumerate(self.nodes)}
        self._prefix = runner.context.namespace + "/"
        self._next_frame_s = 0.0
        self._last_info: Any = None
        self.ended: str | None = None

    # -- what the server asks -------------------------------------------------------------------------
    def tree(self) -> dict[str, Any]:
        return {"mode": self.mode, "mission": self.runner.mission.name, "nodes": self.entries,
                "tick_s": 1.0 / self.runner.tick_rate_hz, "controls": self.control is not None}

    def state(self, query: dict[str, str] | None = None) -> dict[str, Any]:
        """The latest frame, or one built now from the tree (a page that has just connected)."""
        latest = self.hub.latest
        if latest is not None:
            return latest
        return self._frame(self._last_info)

    def control_action(self, action: str, value: Any = None) -> dict[str, Any]:
        control = self.control
        if control is None:
            raise ValueError("this run has no controls (not a simulated run)")
        if self.ended is not None:
            return {"paused": False, "t_s": None, "ended": self.ended}
        t_s = None
        if action == "speed":
            control.set_speed(None if value is None else float(value))
        elif action == "pause":
            t_s = control.pause()
        elif action == "step":
            t_s = control.step()
        elif action == "resume":
            control.resume()
        else:
            raise ValueError(f"unknown action '{action}'; expected pause, resume, step or speed")
        if t_s is not None:
            self.hub.publish(self._frame(self._last_info, paused=True))
        return {"paused": control.paused, "t_s": t_s, "speed": control.speed, "ended": self.ended}

    # -- the observer ---------------------------------------------------------------------------------
    def __call__(self, info: Any) -> None:
        self._last_info = info
        if not self.hub.clients:
            return
        now = time.perf_counter()
        paused = self.control is not None and self.control.paused
        if now < self._next_frame_s and not paused and info.root.status not in _ENDED:
            return
        self._next_frame_s = now + self.frame_period_s
        self.hub.publish(self._frame(info, paused=paused))

    def finish(self, result: Any) -> None:
        """The run has ended: publish the last frame with its status, and release the gate."""
        self.ended = getattr(result, "status", None) or "ERROR"
        if self.control is not None:
            self.control.close()
        self.hub.publish(self._frame(self._last_info))
        self.hub.close()

    # -- frames ---------------------------------------------------------------------------------------
    def _frame(self, info: Any, *, paused: bool = False) -> dict[str, Any]:
        status = [n.status.name for n in self.nodes]
        active = []
        tip = self.runner.root.tip()
        while tip is not None:
            if id(tip) in self._index:
                active.append(self._index[id(tip)])
            tip = tip.parent
        report = self.runner.report
        failures = [{"node": f.node, "reason": f.reason, "message": f.message, "t_s": f.t_s}
                    for f in report.failures]
        t_s = info.t_s if info is not None else None
        if self.vehicle is not None:      # the device's own clock: a recording proxy would log the read
            try:
                t_s = float(self.vehicle.clock.now_s())
            except Exception:  # noqa: BLE001 - a clock that can no longer be read (the run is over)
                pass
        return {"t_s": t_s, "tick": self.runner.ticks, "phase": info.phase if info is not None else None,
                "status": status, "active": active[::-1],
                "failures": place_failures(failures, self.names, status),
                "blackboard": self._blackboard(), "view": self._view(), "paused": paused,
                "speed": self.control.speed if self.control is not None else None, "ended": self.ended}

    def _blackboard(self) -> dict[str, Any]:
        prefix = self._prefix
        storage = py_trees.blackboard.Blackboard.storage
        return json_safe({key[len(prefix):]: value for key, value in list(storage.items())
                          if key.startswith(prefix)})

    def _view(self) -> dict[str, Any]:
        view: dict[str, Any] = {}
        vehicle = self.vehicle
        if vehicle is None:
            return view
        try:
            nav = vehicle.navigation.estimate()
            view["estimate"] = pose_2d(list(nav.position_m), list(nav.rpy_rad))
            if nav.landmark is not None:
                view["panel"] = pose_2d(list(nav.landmark.position_m), list(nav.landmark.rpy_rad))
        except Exception:  # noqa: BLE001 - a view that cannot be drawn now is left out
            pass
        truth = getattr(vehicle, "truth", None)
        if callable(truth):
            try:
                view["truth"] = truth_view(truth())
            except Exception:  # noqa: BLE001
                pass
        return json_safe(view)
