"""The replay side of the monitor: the frame at any mission time of a recorded run.

::

    playback = Playback(read_log("run.mcap"))
    frame = playback.at(12.35)        # statuses, phase, blackboard, failures and top view at t = 12.35 s

The log is read with the replay module's reader (:func:`iauv.tools.recorder.read_log`) and every node's
status follows the rule of ``iauv replay --timeline`` (:func:`iauv.tools.replay.shown_transition`): the
status a node shows at time T is its last transition the timeline prints at or before T (INVALID after
RUNNING is HALTED, other resets are left out, so a node keeps its last outcome until it runs again). The
phase is the one the runner recorded in the last segment at or before T, the blackboard holds every key's
last recorded value, the failures are those recorded so far. The top view takes the navigation estimate
the tree last read and the truth the recorder sampled (once per second of mission time).

The tree's labels (parameters, conditions, ``try`` roles) come from the mission texts stored in the log,
rebuilt without a vehicle; a log whose mission no longer builds to the recorded tree is shown with the
recorded names and classes only.
"""

from __future__ import annotations

import bisect
import tempfile
from collections.abc import Mapping
from typing import Any

from iauv.errors import InputError
from iauv.executive.display import build_for_display, describe_nodes
from iauv.tools.monitor.frames import place_failures, pose_2d, truth_view
from iauv.tools.recorder import RecordedLog
from iauv.tools.replay import load_recorded_mission, shown_transition


class Playback:
    """Frames of a recorded run by mission time."""

    mode = "replay"

    def __init__(self, log: RecordedLog) -> None:
        if not log.ticks:
            raise InputError("the log holds no complete tick", file=log.path)
        self.log = log
        self.entries = _entries(log)
        self.names = [n["name"] for n in log.tree]
        self.times: list[float] = []
        self._states: list[dict[str, Any]] = []
        status = ["INVALID"] * len(log.tree)
        raw = ["INVALID"] * len(log.tree)
        blackboard: dict[str, Any] = {}
        failures: list[dict[str, Any]] = []
        view: dict[str, Any] = {}
        tick = None
        for seg, msg in enumerate(log.ticks):
            tick = msg.get("tick") if msg.get("tick") is not None else tick
            changes = msg.get("status") or ()
            if changes:
                status = list(status)
                for index, new in changes:
                    if 0 <= index < len(status):
                        shown = shown_transition(raw[index], new)
                        raw[index] = new
                        if shown is not None:
                            status[index] = shown
            if msg.get("blackboard"):
                blackboard = {**blackboard, **msg["blackboard"]}
            if msg.get("failures"):
                failures = [*failures, *msg["failures"]]
            view = self._view(seg, view)
            end = (msg.get("result") or {}).get("status") if msg.get("kind") == "end" else None
            self.times.append(float(msg.get("t_s") or 0.0))
            self._states.append({"t_s": self.times[-1], "tick": tick, "segment": seg,
                                 "kind": msg.get("kind"), "phase": msg.get("phase"), "status": status,
                                 "failures": failures, "blackboard": blackboard, "view": view,
                                 "ended": end})

    def _view(self, seg: int, before: dict[str, Any]) -> dict[str, Any]:
        view = dict(before)
        reads = self.log.inputs[seg].get("reads") or {} if seg < len(self.log.inputs) else {}
        navs = reads.get("nav")
        if navs:
            nav = navs[-1][1]
            if isinstance(nav, Mapping) and "position_m" in nav:
                view["estimate"] = pose_2d(nav.get("position_m"), nav.get("rpy_rad"))
                landmark = nav.get("landmark")
                if isinstance(landmark, Mapping):
                    view["panel"] = pose_2d(landmark.get("position_m"), landmark.get("rpy_rad"))
        truth = self.log.truths[seg] if seg < len(self.log.truths) else None
        if truth is not None:
            seen = truth_view(truth)
            if seen:
                view["truth"] = seen
        return view

    # -- what the server asks -------------------------------------------------------------------------
    def tree(self) -> dict[str, Any]:
        meta = self.log.metadata
        return {"mode": self.mode, "mission": meta.get("mission_name", "?"), "nodes": self.entries,
                "start_s": self.times[0], "end_s": self.times[-1], "complete": self.log.complete,
                "tick_s": 1.0 / float((meta.get("runner") or {}).get("tick_rate_hz") or 10.0),
                "seed": meta.get("seed"), "scenario": meta.get("scenario_name"), "controls": False}

    def at(self, t_s: float) -> dict[str, Any]:
        """The frame at mission time ``t_s``: after every segment stamped at or before it."""
        i = bisect.bisect_right(self.times, t_s + 1e-9) - 1
        if i < 0:
            return {"t_s": t_s, "tick": None, "segment": None, "phase": None,
                    "status": ["INVALID"] * len(self.names), "active": [], "failures": [],
                    "blackboard": {}, "view": {}, "ended": None}
        state = self._states[i]
        status = state["status"]
        return {**state, "t_s": t_s, "active": [k for k, s in enumerate(status) if s == "RUNNING"],
                "failures": place_failures(state["failures"], self.names, status)}

    def state(self, query: Mapping[str, str] | None = None) -> dict[str, Any]:
        text = (query or {}).get("t")
        if text is None:
            return self.at(self.times[0])
        try:
            t_s = float(text)
        except ValueError:
            raise ValueError(f"invalid time '{text}': expected seconds") from None
        return self.at(t_s)

    def control_action(self, action: str, value: Any = None) -> dict[str, Any]:
        raise ValueError("a replayed run has no run controls; use the time slider")


def _entries(log: RecordedLog) -> list[dict[str, Any]]:
    recorded = log.tree
    try:
        with tempfile.TemporaryDirectory(prefix="iauv-monitor-") as folder:
            entries = describe_nodes(build_for_display(load_recorded_mission(log, folder)))
    except (InputError, OSError, ValueError, KeyError):
        entries = []
    if [e["name"] for e in entries] == [n["name"] for n in recorded]:
        for entry, node in zip(entries, recorded, strict=True):
            entry["path"] = node["path"]
        return entries
    depth: dict[int, int] = {}
    out = []
    for node in recorded:      # the mission no longer builds to this tree: names and classes only
        parent = node.get("parent")
        depth[node["index"]] = 0 if parent is None else depth.get(parent, 0) + 1
        out.append({"index": node["index"], "parent": parent, "depth": depth[node["index"]],
                    "name": node["name"], "kind": node.get("class", ""), "phase": node.get("phase"),
                    "role": None, "params": {}, "condition": None, "reason": None, "on_failure": [],
                    "path": node["path"]})
    return out
