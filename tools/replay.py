"""Deterministic replay of a recorded run, its verification, and its timeline.

::

    iauv replay LOG [--verify] [--timeline] [--mission FILE] [--json]

A replay rebuilds the mission's tree (from the mission texts stored in the log, or from ``--mission``) and
ticks it with the same runner settings and the same generator state against a :class:`ReplayVehicle`:
no simulator, only the recorded inputs served segment by segment (see :mod:`executive.recorder`), while
the tree's requests are captured. ``--verify`` checks that every segment's node status changes, failures
(node, reason, message, time) and vehicle requests are identical to the recording and prints the first
divergence (tick, node, expected, got); it exits 1 if there is one. With an edited ``--mission`` the
replay also lists the nodes whose status sequences differ. ``--timeline`` prints the recorded run as
phases, node transitions, faults and failures, without re-executing anything (it reads a log cut short
by a killed run up to its last complete tick).

Simplifications, stated plainly: the replay serves what the vehicle *reported*, so a replay with an edited
mission shows how the edited tree would have decided on the same inputs, not how the vehicle would have
responded to different requests. A read the recording never made is served the latest value recorded
for that key before (a detection, the navigation estimate), or, if there is none, ``None`` for detections
and an error otherwise. Faults are not re-fired (their effects are in the recorded inputs).

Exit status: 0 identical (or no check asked), 1 a divergence with ``--verify``, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from iauv.errors import CommandLineError, InputError
from iauv.executive.loader import load_mission
from iauv.executive.runner import RunnerConfig
from iauv.tools.arguments import Parser
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.logcheck import corrupt, log_content, stored_name, write_stored_files
from iauv.tools.recorder import (
    OUTCOMES,
    RecordedLog,
    Trace,
    decode_arm,
    decode_detection,
    decode_event,
    decode_goal_status,
    decode_navigation,
    decode_request,
    generator_from_state,
    read_log,
)
from iauv.tools.stopping import RunInterrupted, interrupted_result
from iauv.vehicles.arm_kinematics import load_arm_config
from iauv.vehicles.hal import ArmState, Detection, DetectionKind, Event, MotionRequest, NavigationEstimate


class ReplayExhausted(Exception):  # noqa: N818 - the end of the recorded inputs, not an error
    """The replay asked for a segment past the end of the log."""


class MissingInput(LookupError):
    """The replayed tree read something the recording never read."""


_NOTHING = object()


# ---------------------------------------------------------------------------------------------------------
# The replay vehicle


class _Clock:
    def __init__(self, v: ReplayVehicle) -> None:
        self._v = v

    def now_s(self) -> float:
        return self._v.serve("now", float)


class _Navigation:
    def __init__(self, v: ReplayVehicle) -> None:
        self._v = v

    def estimate(self) -> NavigationEstimate:
        return self._v.serve("nav", decode_navigation)

    def forget_panel(self) -> None:
        self._v.capture()


class _Perception:
    def __init__(self, v: ReplayVehicle) -> None:
        self._v = v
        self._enabled: set[DetectionKind] = set()

    def latest(self, kind: DetectionKind) -> Detection | None:
        return self._v.serve("det/" + kind.value, decode_detection, default=None)

    def enable(self, kind: DetectionKind, enabled: bool) -> None:
        self._v.capture()
        (self._enabled.add if enabled else self._enabled.discard)(kind)

    def enabled(self, kind: DetectionKind) -> bool:
        return kind in self._enabled


class _Motion:
    def __init__(self, v: ReplayVehicle) -> None:
        self._v = v

    def request(self, request: MotionRequest) -> None:
        self._v.capture()

    def cancel(self, requester: str) -> None:
        self._v.capture()

    def active_requests(self) -> list[MotionRequest]:
        return self._v.serve("active_requests", lambda raw: [decode_request(r) for r in raw])


class _Arm:
    def __init__(self, v: ReplayVehicle) -> None:
        self._v = v

    def state(self) -> ArmState:
        return self._v.serve("arm", decode_arm)

    def request_joint_velocities(self, qdot_radps: Any, requester: str) -> None:
        self._v.capture()

    def set_jaw(self, closed: bool) -> None:
        self._v.capture()

    def set_zero(self) -> None:
        self._v.capture()

    def request_tool(self, target_base_m: Any, requester: str, jaw_angle_rad: float | None = None) -> None:
        self._v.capture()

    def request_joints(self, q_rad: Any, requester: str) -> None:
        self._v.capture()

    def goal_status(self, requester: str) -> Any:
        return self._v.serve("arm.goal_status", decode_goal_status)

    def config(self) -> Any:
        return load_arm_config()            # the arm's description (not recorded: it is static)

    def camera_calibration(self) -> Any:
        return self._v.serve("arm.camera_calibration", lambda raw: np.asarray(raw, dtype=float))

    def calibrate_camera(self, since_s: float) -> Any:
        self._v.capture()
        return self.camera_calibration()


_ERRORS: dict[str, type[Exception]] = {"RuntimeError": RuntimeError, "ValueError": ValueError,
                                       "KeyError": KeyError, "AttributeError": AttributeError}


class ReplayVehicle:
    """Serves a log's recorded inputs, one segment per ``advance``; counts the requests it receives (a
    :class:`RecordingVehicle` around it records them). Raises :class:`ReplayExhausted` when advanced past
    the last recorded segment."""

    def __init__(self, inputs: Sequence[Mapping[str, Any]]) -> None:
        if not inputs:
            raise ValueError("a replay needs at least one recorded segment")
        self.inputs = list(inputs)
        self.index = 0
        self.outputs = 0
        self.event_calls = 0
        self.exhausted = False
        self._latest: dict[str, Any] = {}
        self._cache: dict[tuple[str, int], Any] = {}
        self.clock = _Clock(self)
        self.navigation = _Navigation(self)
        self.perception = _Perception(self)
        self.motion = _Motion(self)
        self.arm = _Arm(self)

    @property
    def _reads(self) -> Mapping[str, list[list[Any]]]:
        return self.inputs[min(self.index, len(self.inputs) - 1)]["reads"]

    def serve(self, key: str, decode: Callable[[Any], Any], default: Any = _NOTHING) -> Any:
        entries = self._reads.get(key)
        if entries and entries[0][0] <= self.outputs:
            chosen = 0
            for i in range(1, len(entries)):
                if entries[i][0] <= self.outputs:
                    chosen = i
                else:
                    break
            cache_key, raw = (key, chosen), entries[chosen][1]
        elif key in self._latest:
            cache_key, raw = (key, -1), self._latest[key]
        elif default is not _NOTHING:
            return default
        else:
            raise MissingInput(f"the recording never read '{key}' before segment {self.index}")
        if isinstance(raw, dict) and "__error__" in raw:
            raise _ERRORS.get(raw["__error__"], RuntimeError)(raw["message"])
        value = self._cache.get(cache_key, _NOTHING)
        if value is _NOTHING:
            value = decode(raw)
            self._cache[cache_key] = value
        return value

    def capture(self) -> None:
        self.outputs += 1

    # -- the vehicle --------------------------------------------------------------------------------
    def events(self) -> list[Event]:
        calls = self._reads.get("events") or []
        i = self.event_calls
        self.event_calls += 1
        return [decode_event(e) for e in calls[i][1]] if i < len(calls) else []

    def docked(self) -> bool:
        return bool(self.serve("docked", bool))

    def next_segment(self) -> None:
        """Serve the next recorded segment (the replay's recorder calls this after each segment)."""
        for key, entries in self._reads.items():
            if key != "events" and entries:
                self._latest[key] = entries[-1][1]
        self.index += 1
        self.outputs = 0
        self.event_calls = 0
        self._cache.clear()

    def advance(self, dt_s: float) -> None:
        if self.index >= len(self.inputs):
            self.exhausted = True
            raise ReplayExhausted(f"the log ends after segment {len(self.inputs) - 1}")

    def safe_stop(self) -> None:
        self.capture()

    def surface(self) -> None:
        self.capture()


# ---------------------------------------------------------------------------------------------------------
# Replaying


@dataclass
class Divergence:
    segment: int
    tick: int | None
    t_s: float | None
    what: str            # "status", "failure", "output", "segment"
    node: str
    expected: Any
    got: Any
    also: list[str] = field(default_factory=list)   # other nodes whose status differs in that segment

    def __str__(self) -> str:
        when = f"tick {self.tick}" if self.tick is not None else f"segment {self.segment}"
        t = f" (t = {self.t_s:.2f} s)" if isinstance(self.t_s, (int, float)) else ""
        also = f" (and {len(self.also)} more nodes)" if self.also else ""
        return (f"first divergence at {when}{t}: {self.what} of '{self.node}': expected "
                f"{_short(self.expected)}, got {_short(self.got)}{also}")


@dataclass
class NodeDifference:
    node: str
    expected: list[str] | None   # ["RUNNING@11.6s", "FAILURE@14.6s"]; None: not in the recorded tree
    got: list[str] | None        # the same for the replay; None: not in the replayed tree


@dataclass
class ReplayResult:
    log: RecordedLog
    trace: Trace                       # the replayed run
    status: str | None                 # the replayed run's status (None: it reached the end of the log)
    divergence: Divergence | None
    differences: list[NodeDifference] = field(default_factory=list)
    compared_segments: int = 0

    @property
    def identical(self) -> bool:
        return self.divergence is None


def _short(value: Any, limit: int = 240) -> str:
    text = json.dumps(value, sort_keys=True) if not isinstance(value, str) else value
    return text if len(text) <= limit else text[:limit] + "..."


def load_recorded_mission(log: RecordedLog, folder: str | Path) -> Any:
    """Write the mission texts stored in ``log`` under ``folder`` and load the mission from there."""
    texts = log.metadata.get("mission_texts") or {}
    name = log.metadata.get("mission_file")
    if not isinstance(texts, dict) or not texts or not isinstance(name, str) or name not in texts:
        raise InputError("the log holds no mission text; give --mission", file=log.path)
    root = Path(folder)
    write_stored_files(root, texts, log.path)     # every stored name confined to the folder
    params = log.metadata.get("mission_parameters") or None
    if params is not None and not isinstance(params, dict):
        raise corrupt(log.path, "the recorded mission parameters are malformed")
    try:
        return load_mission(root.joinpath(*stored_name(name, log.path).parts), overrides=params)
    except InputError as exc:
        # Named as the log's stored file, not the replay's temporary folder (gone when this is read).
        where = exc.file
        if where is not None and Path(where).is_relative_to(root):
            where = Path(where).relative_to(root).as_posix()
        at = ":".join(str(p) for p in (where, exc.line, exc.column) if p is not None)
        raise InputError(f"the stored mission {at}: {exc.message}" if at else
                         f"the stored mission: {exc.message}", file=log.path) from None


def replay(log: RecordedLog | str | Path, mission: Any = None,
           substitutions: Mapping[str, Any] | None = None) -> ReplayResult:
    """Re-execute the tree against ``log``'s inputs and compare with the recording.

    ``mission``: a loaded mission, a mission file, or None for the mission stored in the log.
    ``substitutions``: the behaviour substitutions the recorded run used (a log names them in its
    metadata but cannot hold the code); without them such a log is refused.
    """
    if not isinstance(log, RecordedLog):
        log = read_log(log)
    if not log.inputs:
        raise InputError("the log holds no complete tick", file=log.path)
    edited = mission is not None
    needed = log.metadata.get("substitutions") or []
    missing = sorted(set(needed) - set(substitutions or {}))
    if missing:
        raise InputError(f"the recorded run substituted behaviours {', '.join(missing)}; replay it with "
                         f"the same substitutions", file=log.path)
    with tempfile.TemporaryDirectory(prefix="iauv-replay-") as folder:
        if mission is None:
            mission = load_recorded_mission(log, folder)
        elif isinstance(mission, (str, Path)):
            mission = load_mission(mission)
            overrides = _recorded_overrides(log, folder)
            if overrides:
                usable = {k: v for k, v in overrides.items() if k in mission.parameters}
                mission = load_mission(mission.file, usable or None)
        meta = log.metadata
        runner_meta = meta.get("runner") or {}
        config = RunnerConfig.model_validate(runner_meta["config"]) if "config" in runner_meta else None
        served = ReplayVehicle(log.inputs)
        spec = RunSpec(mission, seed=meta.get("seed"), keep_trace=True,
                       tick_rate_hz=runner_meta.get("tick_rate_hz"), timeout_s=runner_meta.get("timeout_s"),
                       on_failure=runner_meta.get("on_failure"), runner_config=config,
                       substitutions=substitutions)
        run = assemble(spec, vehicle=served, rng=generator_from_state(meta["rng_state"]), report_truth=False,
                       metadata=meta, on_segment=served.next_segment)
        runner, recorder = run.runner, run.recorder
        assert recorder is not None
        end = log.end or {}
        if isinstance(end.get("cleanup_tick_limit"), int):
            runner.cleanup_tick_limit = end["cleanup_tick_limit"]   # the recorded run's stop was shortened
        stop_tick, signame = _interruption(log)
        if stop_tick is not None:
            def stopper(info: Any) -> None:
                if info.tick >= stop_tick:
                    recorder.stop_requested = signame
            runner.observers.insert(len(runner.observers) - 1, stopper)   # before the recorder, as recorded
        status: str | None = None
        result: Any = None
        try:
            result = runner.run()
            status = result.status
        except RunInterrupted as exc:
            result = interrupted_result(runner, served, str(exc))
            status = result.status
        except ReplayExhausted:
            status = None
        recorder.close(result, status=status)
    trace = recorder.trace
    limit = len(log.ticks) if log.complete else len(log.ticks)
    divergence = compare(log.tree, log.ticks, trace.tree, trace.ticks, complete=log.complete)
    differences = node_differences(log.trace, trace, limit=None if log.complete else limit) if edited else []
    return ReplayResult(log=log, trace=trace, status=status, divergence=divergence, differences=differences,
                        compared_segments=min(limit, len(trace.ticks)))


def _recorded_overrides(log: RecordedLog, folder: str | Path) -> dict[str, Any]:
    """The mission parameters the recorded run set away from its mission's defaults (an edited mission
    replays with the same ones; its own edited defaults apply to the rest)."""
    recorded = log.metadata.get("mission_parameters") or {}
    texts, name = log.metadata.get("mission_texts") or {}, log.metadata.get("mission_file")
    if not isinstance(recorded, dict) or not recorded or not isinstance(texts, dict) or name not in texts:
        return {}
    root = Path(folder) / "recorded-defaults"
    write_stored_files(root, texts, log.path)
    defaults = load_mission(root.joinpath(*stored_name(name, log.path).parts)).parameters
    return {k: v for k, v in recorded.items() if defaults.get(k, _NOTHING) != v}


def _interruption(log: RecordedLog) -> tuple[int | None, str]:
    """The last tick of a run a signal stopped, and the signal's name."""
    end = log.end
    if end is None or (end.get("result") or {}).get("status") != "INTERRUPTED":
        return None, ""
    ticks = [m["tick"] for m in log.ticks if m.get("kind") == "tick"]
    signame = "SIGINT"
    for failure in end.get("failures", ()):
        if failure.get("reason") == "INTERRUPTED":
            signame = failure["message"].rsplit(" ", 1)[-1]
    return (ticks[-1] if ticks else 0), signame


def _status_map(tree: Sequence[Mapping[str, Any]], msg: Mapping[str, Any]) -> dict[str, str]:
    return {tree[i]["path"]: s for i, s in msg.get("status", ()) if 0 <= i < len(tree)}


def _output_node(output: Sequence[Any]) -> str:
    method, args = output[0], output[1]
    if method == "motion.request" and isinstance(args, Mapping):
        return str(args.get("requester"))
    if method == "motion.cancel":
        return str(args)
    if method == "arm.request_joint_velocities" and isinstance(args, list) and len(args) == 2:
        return str(args[1])
    return "vehicle"


def compare(tree_a: Sequence[Mapping[str, Any]], ticks_a: Sequence[Mapping[str, Any]],
            tree_b: Sequence[Mapping[str, Any]], ticks_b: Sequence[Mapping[str, Any]], *,
            complete: bool = True) -> Divergence | None:
    """The first difference between a recording (a) and a replay (b): per segment, the node status changes
    (by node path), then the failures, then the vehicle requests. With ``complete`` False (a log cut
    short), the replay may go on past the recording."""
    for seg in range(min(len(ticks_a), len(ticks_b))):
        a, b = ticks_a[seg], ticks_b[seg]
        tick, t_s = a.get("tick"), a.get("t_s")

        def diverge(what: str, node: str, expected: Any, got: Any, seg: int = seg, tick: Any = tick,
                    t_s: Any = t_s) -> Divergence:
            return Divergence(seg, tick, t_s, what, node, expected, got)

        if a.get("kind") != b.get("kind"):
            return diverge("segment", "run", a.get("kind"), b.get("kind"))
        sa, sb = _status_map(tree_a, a), _status_map(tree_b, b)
        if sa != sb:
            order = [n["path"] for n in tree_a] + [n["path"] for n in tree_b]
            differ = [p for p in dict.fromkeys(order) if sa.get(p) != sb.get(p)]
            # Name the node where it started: the deepest one that ran or ended differently (its
            # ancestors follow it, its halted children are consequences).
            decided = [p for p in differ if "INVALID" not in (sa.get(p), sb.get(p))] or differ
            path = max(decided, key=lambda p: p.count("/"))
            div = diverge("status", path, sa.get(path, "no change"), sb.get(path, "no change"))
            div.also = [p for p in differ if p != path]
            return div
        fa, fb = list(a.get("failures", ())), list(b.get("failures", ()))
        for i in range(max(len(fa), len(fb))):
            x, y = (fa[i] if i < len(fa) else None), (fb[i] if i < len(fb) else None)
            if x != y:
                return diverge("failure", (x or y or {}).get("node", "?"), x, y)
        oa, ob = list(a.get("outputs", ())), list(b.get("outputs", ()))
        for i in range(max(len(oa), len(ob))):
            x, y = (oa[i] if i < len(oa) else None), (ob[i] if i < len(ob) else None)
            if x != y:
                return diverge("output", _output_node(x or y), x, y)
    if len(ticks_a) != len(ticks_b) and (complete or len(ticks_b) < len(ticks_a)):
        seg = min(len(ticks_a), len(ticks_b))
        longer = ticks_a if len(ticks_a) > len(ticks_b) else ticks_b
        msg = longer[seg]
        expected = ticks_a[seg].get("kind") if seg < len(ticks_a) else "the end of the run"
        got = ticks_b[seg].get("kind") if seg < len(ticks_b) else "the end of the run"
        return Divergence(seg, msg.get("tick"), msg.get("t_s"), "segment", "run", expected, got)
    return None


def node_differences(recorded: Trace, replayed: Trace, limit: int | None = None) -> list[NodeDifference]:
    """The nodes whose status sequences or their times differ between two runs (by path), and the nodes
    only one tree has. Each difference lists ``STATUS@time`` entries."""
    if limit is not None:
        replayed = Trace(replayed.tree, replayed.ticks[:limit], replayed.truths[:limit])
    def timed(trace: Trace, path: str) -> list[str] | None:
        if path not in trace.paths:
            return None
        return [f"{status}@{t_s:.1f}s" if isinstance(t_s, (int, float)) else status
                for t_s, status in trace.timed_statuses(path)]

    out = []
    for path in dict.fromkeys([*recorded.paths, *replayed.paths]):
        a, b = timed(recorded, path), timed(replayed, path)
        if a != b:
            out.append(NodeDifference(path, a, b))
    return out


# ---------------------------------------------------------------------------------------------------------
# The timeline


def timeline(log: RecordedLog | Trace) -> list[str]:
    """The run as lines ``"   12.3 s  ..."``: phases, node transitions (resets left out), faults, failures,
    and how the run ended (or that the log stops before the end)."""
    trace = log.trace if isinstance(log, RecordedLog) else log
    lines: list[str] = []
    meta = trace.metadata
    head = f"mission {meta.get('mission_name', '?')}"
    if meta.get("seed") is not None:
        head += f", seed {meta['seed']}"
    if meta.get("scenario_name"):
        head += f", scenario {meta['scenario_name']}"
    lines.append(head)
    tree = trace.tree
    last = ["INVALID"] * len(tree)
    active_faults: list[Any] = []
    last_tick, last_t = None, 0.0
    for seg, msg in enumerate(trace.ticks):
        t_s = msg.get("t_s") or 0.0
        stamp = f"{t_s:9.1f} s  "
        if msg.get("tick") is not None:
            last_tick, last_t = msg["tick"], t_s
        for fault in msg.get("faults", ()):
            lines.append(f"{stamp}fault injected: {_fault_text(fault)}")
            active_faults.append(fault)
        truth = trace.truths[seg] if seg < len(trace.truths) else None
        if isinstance(truth, Mapping) and isinstance(truth.get("active_faults"), list):
            now = truth["active_faults"]
            for fault in now:      # the world's own (timed) faults, seen at the truth's sampling rate
                if fault not in active_faults:
                    lines.append(f"{stamp}fault active: {_fault_text(fault)}")
            for fault in active_faults:
                if fault not in now:
                    lines.append(f"{stamp}fault ended: {_fault_text(fault)}")
            active_faults = list(now)
        for index, status in msg.get("status", ()):
            if not 0 <= index < len(tree):
                continue
            node = tree[index]
            before, last[index] = last[index], status
            status = shown_transition(before, status)
            if status is None:
                continue
            if node.get("phase"):
                word = "started" if status == "RUNNING" else status
                lines.append(f"{stamp}== phase {node['phase']} {word}")
            lines.append(f"{stamp}   {node['path']}: {status}")
        for failure in msg.get("failures", ()):
            lines.append(f"{stamp}!! {failure['reason']} at {failure['node']}: {failure['message']}")
    end = trace.end
    if end is None:
        where = f"tick {last_tick} (t = {last_t:.1f} s)" if last_tick is not None else "its start"
        lines.append(f"log ends at {where}: the run did not finish (the recording was cut short)")
    else:
        status = (end.get("result") or {}).get("status")
        last_failure = trace.last_failure
        tail = ""
        if status != "SUCCESS" and last_failure:
            tail = f" ({last_failure['reason']}: {last_failure['message']})"
        lines.append(f"{(end.get('t_s') or 0.0):9.1f} s  run ended: {status}{tail}")
    return lines


def shown_transition(before: str, status: str) -> str | None:
    """How the timeline shows a node's change from ``before`` to ``status``: INVALID after RUNNING is
    ``HALTED``; any other change to INVALID (a reset) is left out (None); the rest as they are."""
    if status == "INVALID":
        return "HALTED" if before == "RUNNING" else None
    return status


def _fault_text(fault: Any) -> str:
    if not isinstance(fault, Mapping):
        return str(fault)
    params = ", ".join(f"{k}={v}" for k, v in (fault.get("params") or {}).items())
    return f"{fault.get('kind')}({params})" + (f" for {fault['duration_s']:g} s" if fault.get("duration_s")
                                              else "")


# ---------------------------------------------------------------------------------------------------------
# The command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="an MCAP log written by 'iauv run --log'")
    parser.add_argument("--verify", action="store_true",
                        help="check that the replay is identical to the recording (exit 1 if not)")
    parser.add_argument("--timeline", action="store_true", help="print the recorded run as a timeline")
    parser.add_argument("--mission", metavar="FILE", help="replay this (edited) mission instead of the "
                                                          "recorded one and report the nodes that differ")
    parser.add_argument("--json", action="store_true", help="print the comparison as JSON")


def run_command(args: argparse.Namespace, out: Callable[[str], None] = print) -> int:
    path = Path(args.log)
    if not path.is_file():
        raise CommandLineError(f"replay: no such log '{args.log}'")
    if args.mission is not None and not Path(args.mission).is_file():
        raise CommandLineError(f"--mission: no such file '{args.mission}'")
    log = read_log(path)
    if args.timeline:
        with log_content(path, "timeline"):
            lines = timeline(log)
        for line in lines:
            out(line)
        if not (args.verify or args.mission):
            return 0
    with log_content(path, "replay"):
        try:
            result = replay(log, args.mission)
        except MissingInput as exc:
            raise InputError(f"{exc}: the replayed tree reads what the recorded run did not (an edited "
                             f"mission, or a damaged log)", file=path) from None
    if args.json:
        out(json.dumps(_as_json(result), indent=2))
    else:
        for line in describe(result):
            out(line)
    return 1 if args.verify and not result.identical else 0


def describe(result: ReplayResult) -> list[str]:
    log = result.log
    kept = "complete" if log.complete else "cut short"
    lines = [f"replayed {result.compared_segments} of {len(log.ticks)} recorded segments ({kept} log); "
             f"replay status {result.status or 'not finished (end of log)'}"]
    if result.divergence is None:
        lines.append("verify: identical")
    else:
        lines.append(f"verify: {result.divergence}")
    for diff in result.differences:
        expected = "absent" if diff.expected is None else " ".join(diff.expected) or "never ran"
        got = "absent" if diff.got is None else " ".join(diff.got) or "never ran"
        lines.append(f"differs: {diff.node}: recorded {expected}; replayed {got}")
    return lines


def _as_json(result: ReplayResult) -> dict[str, Any]:
    div = result.divergence
    return {
        "identical": result.identical,
        "status": result.status,
        "complete_log": result.log.complete,
        "compared_segments": result.compared_segments,
        "divergence": None if div is None else {
            "segment": div.segment, "tick": div.tick, "t_s": div.t_s, "what": div.what, "node": div.node,
            "expected": div.expected, "got": div.got},
        "differences": [{"node": d.node, "recorded": d.expected, "replayed": d.got}
                        for d in result.differences],
    }


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m iauv.tools.replay LOG ...`` (the same as ``iauv replay``)."""
    parser = Parser(prog="iauv replay", description="Replay a recorded run without the simulator.")
    add_arguments(parser)
    try:
        return run_command(parser.parse_args(argv))
    except InputError as exc:
        print(str(exc), file=sys.stderr)
        return 2


__all__ = ["OUTCOMES", "Divergence", "MissingInput", "NodeDifference", "ReplayExhausted", "ReplayResult",
           "ReplayVehicle", "compare", "describe", "load_recorded_mission", "main", "node_differences",
           "replay", "run_command", "shown_transition", "timeline"]

if __name__ == "__main__":
    sys.exit(main())
