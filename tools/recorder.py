"""Record a run, tick by tick, at the hardware-interface boundary, into an MCAP log.

::

    run = assemble(RunSpec("missions/dock.yaml", seed=3, log_path="dock.mcap", keep_trace=True))
    result = run.run(handle_signals=True)       # SIGINT / SIGTERM end the run cleanly
    trace = run.trace                           # or read_log("dock.mcap").trace

(:func:`iauv.tools.assembly.assemble` builds recorded runs; this module holds the pieces.)

What is recorded. The behaviours' view of the vehicle is wrapped in a recording proxy
(:class:`RecordingVehicle`): every read the tree makes (``clock.now_s``, ``navigation.estimate``,
``perception.latest``, ``arm.state``, ``motion.active_requests``, ``docked``, ``events``) and every
request it sends (``motion.request``/``cancel``, ``perception.enable``, the arm's requests, ``safe_stop``,
``surface``) is captured. The log is a sequence of *segments*: a segment holds what happened between two
``advance`` calls of the simulated clock, i.e. one tick of the tree, or one cleanup step after the tree
ended, or the end of the run. Each segment is written as one JSON message on ``/iauv/tick``, preceded
(once per second of mission time, and at the end) by the simulator's true state on ``/iauv/truth``
(``{"segment", "truth": vehicle.truth()}``, for analysis only, never replayed):

- the tree's side: ``{"segment", "kind": "tick"|"cleanup"|"end", "tick", "t_s", "phase", "status":
  [[node_index, STATUS], ...] (changes since the previous segment), "failures": [...] (new),
  "blackboard": {key: value} (changed keys), "outputs": [[method, args], ...] (the requests sent),
  "faults": [...] (injected this segment)}``; the ``end`` segment also carries the run's ``result``
  (status and summary) and the motion requests still active after the safe stop;
- the inputs: ``"reads": {key: [[n_outputs, value], ...]}``. A read is stored when its value differs from
  the previous read of the same key in the segment; ``n_outputs`` is the number of requests the tree had
  sent in the segment when that value was first seen (a request such as ``arm.set_zero`` may change what
  the next read returns). A read that returns the very object last seen before the segment (a detection
  not renewed since) is not stored again: the replay carries the last value forward. ``events`` stores
  every call. Float arrays of more than a vector (covariances, transforms) are stored exactly as base64
  of their little-endian float64 bytes (``{"f8", "shape"}``); positions, attitudes and velocities as plain
  numbers, so they plot in Foxglove.

Before the first segment: an MCAP metadata record ``iauv`` (mission file texts, seed, scenario text,
options, the run generator's state, the runner's configuration) and one ``/iauv/tree`` message (the nodes
in pre-order, with their parent, class, phase and source location). Messages are written unchunked and
the file is flushed after every segment, so a run killed with SIGKILL leaves a log readable up to its last
complete tick
(:func:`read_log` stops quietly at a truncated record); a clean end writes the MCAP summary and footer.

Simplifications: node statuses are sampled once per segment (after the tick), so a node that starts and
finishes within one tick shows one transition (INVALID -> SUCCESS); the blackboard is compared per
segment. Reads the tree makes of attributes other than those listed above are forwarded unrecorded.
"""

from __future__ import annotations

import base64
import binascii
import contextlib
import copy
import json
import operator
import struct
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import py_trees
from mcap.data_stream import RecordBuilder
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import StreamReader
from py_trees.behaviour import Behaviour

from iauv import limits
from iauv.errors import InputError
from iauv.tools import logcheck
from iauv.tools.appendfile import open_append
from iauv.tools.log_schemas import SCHEMAS
from iauv.tools.stopping import CleanStop, RunInterrupted
from iauv.vehicles.hal import (
    ArmGoalStatus,
    ArmState,
    Detection,
    DetectionKind,
    Event,
    LandmarkEstimate,
    MotionRequest,
    NavigationEstimate,
    RequestKind,
    VehicleEvent,
)

LOG_FORMAT_VERSION = 1
TOPIC_TREE = "/iauv/tree"
TOPIC_TRUTH = "/iauv/truth"
TOPIC_TICK = "/iauv/tick"
TOPIC_CHECK = "/iauv/check"       # after each segment: the CRC-32 of every byte before it (tools/logcheck.py)
TOPICS = (TOPIC_TREE, TOPIC_TRUTH, TOPIC_TICK, TOPIC_CHECK)


# ---------------------------------------------------------------------------------------------------------
# Plain-data encodings of the hardware-interface types (exact: floats round-trip through JSON)


def _plain(value: Any) -> Any:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return str(value)


def _json_default(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    if isinstance(value, Mapping):
        return dict(value)
    return str(value)


_ENCODER = json.JSONEncoder(separators=(",", ":"), default=_json_default)
_dumps = _ENCODER.encode
# Dataclasses and datetimes go to ``default`` (str) as with the standard encoder; numpy arrays too (tolist).
_ORJSON_OPTIONS = orjson.OPT_PASSTHROUGH_DATACLASS | orjson.OPT_PASSTHROUGH_DATETIME


def _finite(value: Any) -> bool:
    """True when ``value`` (plain data) provably holds no NaN or infinity: orjson writes those as
    ``null``, the standard encoder as ``NaN``/``Infinity``, which read back exactly."""
    t = type(value)
    if t is float:
        return value - value == 0.0
    if t is str or t is int or t is bool or value is None:
        return True
    if t is list or t is tuple:
        return all(_finite(v) for v in value)
    if t is dict:
        return all(_finite(v) for v in value.values())
    return False            # anything else: let the standard encoder decide


def _json(value: Any) -> bytes:
    """``value`` as compact JSON bytes, exactly as the standard encoder would read back (every float
    round-trips). orjson does the work (an order of magnitude faster than the standard encoder, most of
    whose time goes into formatting floats); the standard encoder takes over for what orjson would write
    differently: NaN and infinities (orjson writes ``null``), integers beyond 64 bits, non-string keys."""
    try:
        out = orjson.dumps(value, default=_json_default, option=_ORJSON_OPTIONS)
    except TypeError:
        return _dumps(value).encode()
    if b"null" in out and not _nulls_are_nones(value, out) and not _finite(value):
        return _dumps(value).encode()
    return out


def _nulls_are_nones(value: Any, out: bytes) -> bool:
    """True when every ``null`` in ``out`` (the JSON of ``value``) is one of ``value``'s own None values: a
    tick message's ``phase`` or ``tick``, most often. (A string holding "null" only makes the count
    larger, and then the values are checked one by one.)"""
    if type(value) is not dict:
        return False
    nones = 0
    for v in value.values():
        if v is None:
            nones += 1
    return out.count(b"null") == nones


def _arr(value: Any) -> Any:
    if value is None:
        return None
    if type(value) is np.ndarray:
        return value.tolist()
    return np.asarray(value).tolist()


_NATIVE_F8 = np.dtype("<f8")
_b64 = binascii.b2a_base64


def _packed(value: Any) -> Any:
    """A float64 array as ``{"f8": base64 of its little-endian bytes, "shape": [...]}`` (exact, and much
    cheaper to write than decimal text); other arrays as nested lists."""
    if type(value) is np.ndarray and value.dtype is _NATIVE_F8:     # the usual case: two identity tests
        a = value
    elif value is None:
        return None
    else:
        a = np.asarray(value)
        if a.dtype != np.float64:
            return a.tolist()
        a = a.astype(_NATIVE_F8)
    try:
        text = _b64(a, newline=False)          # straight from the array's memory, when C-contiguous
    except ValueError:
        text = _b64(a.tobytes(), newline=False)
    return {"f8": text.decode("ascii"), "shape": list(a.shape)}


def _unpacked(value: Any) -> Any:
    if value is None:
        return None
    if isinstance(value, Mapping) and "f8" in value:
        return np.frombuffer(base64.b64decode(value["f8"]), dtype="<f8").astype(np.float64).reshape(
            value["shape"])
    return np.asarray(value)


def encode_navigation(est: NavigationEstimate) -> dict[str, Any]:
    # Read once per tick: numpy vectors are listed in place, without a call to _arr each.
    nd = np.ndarray
    lm = est.landmark
    landmark = None
    if lm is not None:
        p, r = lm.position_m, lm.rpy_rad
        landmark = {"position_m": p.tolist() if type(p) is nd else _arr(p),
                    "rpy_rad": r.tolist() if type(r) is nd else _arr(r),
                    "covariance": _packed(lm.covariance),
                    "relative_position_covariance": _packed(lm.relative_position_covariance)}
    p, r, v, w = est.position_m, est.rpy_rad, est.velocity_mps, est.angular_velocity_radps
    t = est.t_s
    return {"t_s": t if type(t) is float else float(t),
            "position_m": p.tolist() if type(p) is nd else _arr(p),
            "rpy_rad": r.tolist() if type(r) is nd else _arr(r),
            "velocity_mps": v.tolist() if type(v) is nd else _arr(v),
            "angular_velocity_radps": w.tolist() if type(w) is nd else _arr(w),
            "position_covariance": _packed(est.position_covariance),
            "velocity_covariance": _packed(est.velocity_covariance), "landmark": landmark}


_np = _unpacked


def decode_navigation(d: Mapping[str, Any]) -> NavigationEstimate:
    lm = d["landmark"]
    landmark = None
    if lm is not None:
        landmark = LandmarkEstimate(position_m=_np(lm["position_m"]), rpy_rad=_np(lm["rpy_rad"]),
                                    covariance=_np(lm["covariance"]),
                                    relative_position_covariance=_np(lm["relative_position_covariance"]))
    return NavigationEstimate(t_s=d["t_s"], position_m=_np(d["position_m"]), rpy_rad=_np(d["rpy_rad"]),
                              velocity_mps=_np(d["velocity_mps"]),
                              angular_velocity_radps=_np(d["angular_velocity_radps"]),
                              position_covariance=_np(d["position_covariance"]),
                              velocity_covariance=_np(d["velocity_covariance"]), landmark=landmark)


def encode_detection(det: Detection | None) -> dict[str, Any] | None:
    if det is None:
        return None
    return {"kind": det.kind._value_, "t_s": float(det.t_s), "camera": det.camera,
            "T_camera_object": _packed(det.T_camera_object), "covariance": _packed(det.covariance),
            "quality": _plain(det.quality), "extras": _plain(det.extras)}


def decode_detection(d: Mapping[str, Any] | None) -> Detection | None:
    if d is None:
        return None
    return Detection(kind=DetectionKind(d["kind"]), t_s=d["t_s"], camera=d["camera"],
                     T_camera_object=_np(d["T_camera_object"]), covariance=_np(d["covariance"]),
                     quality=d["quality"], extras=dict(d["extras"]))


def encode_arm(state: ArmState) -> dict[str, Any]:
    return {"t_s": float(state.t_s), "joint_positions_rad": _arr(state.joint_positions_rad),
            "hall_positions_rad": _arr(state.hall_positions_rad), "initialised": bool(state.initialised),
            "jaw_closed": bool(state.jaw_closed), "at_limits": list(map(bool, state.at_limits))}


def decode_arm(d: Mapping[str, Any]) -> ArmState:
    return ArmState(t_s=d["t_s"], joint_positions_rad=_np(d["joint_positions_rad"]),
                    hall_positions_rad=_np(d["hall_positions_rad"]), initialised=d["initialised"],
                    jaw_closed=d["jaw_closed"], at_limits=tuple(d["at_limits"]))


def encode_event(event: Event) -> dict[str, Any]:
    return {"kind": event.kind._value_, "t_s": float(event.t_s), "detail": event.detail}


def decode_event(d: Mapping[str, Any]) -> Event:
    return Event(kind=VehicleEvent(d["kind"]), t_s=d["t_s"], detail=d["detail"])


def encode_request(req: MotionRequest) -> dict[str, Any]:
    return {"kind": req.kind._value_, "values": list(map(float, req.values)),
            "disable_axis": list(map(bool, req.disable_axis)), "requester": req.requester,
            "priority": int(req.priority), "stamp_s": float(req.stamp_s), "expiry_s": float(req.expiry_s)}


def decode_request(d: Mapping[str, Any]) -> MotionRequest:
    return MotionRequest(kind=RequestKind(d["kind"]), values=tuple(d["values"]),  # type: ignore[arg-type]
                         disable_axis=tuple(d["disable_axis"]),  # type: ignore[arg-type]
                         requester=d["requester"], priority=d["priority"], stamp_s=d["stamp_s"],
                         expiry_s=d["expiry_s"])


def _encode_requests(requests: Sequence[MotionRequest]) -> list[dict[str, Any]]:
    return [encode_request(r) for r in requests]


def encode_error(exc: BaseException) -> dict[str, Any]:
    return {"__error__": type(exc).__name__, "message": str(exc)}


# ---------------------------------------------------------------------------------------------------------
# The recording proxy


_UNSEEN = object()
_SCALARS = (bool, int, float, str, type(None))
_status_of = operator.attrgetter("status")


class Segment:
    """What the tree read and sent between two ``advance`` calls."""

    __slots__ = ("index", "reads", "outputs", "faults")

    def __init__(self, index: int) -> None:
        self.index = index
        self.reads: dict[str, list[list[Any]]] = {}
        self.outputs: list[list[Any]] = []
        self.faults: list[dict[str, Any]] = []


class _ClockProxy:
    def __init__(self, rec: RecordingVehicle) -> None:
        self._rec = rec
        self._inner = rec.inner.clock

    def now_s(self) -> float:
        t = self._inner.now_s()
        rec = self._rec
        if t != rec.now:
            rec.now = t
            rec.note("now", t, float)
        return t


class _NavigationProxy:
    def __init__(self, rec: RecordingVehicle) -> None:
        self._rec = rec
        self._inner = rec.inner.navigation

    def estimate(self) -> NavigationEstimate:
        rec = self._rec
        try:
            est = self._inner.estimate()
        except Exception as exc:
            rec.note_error("nav", exc)
            raise
        if rec.seen.get("nav", _UNSEEN) is not est:
            rec.note("nav", est, encode_navigation)
        return est

    def forget_panel(self) -> None:
        self._rec.output("navigation.forget_panel", None)
        self._inner.forget_panel()


class _PerceptionProxy:
    def __init__(self, rec: RecordingVehicle) -> None:
        self._rec = rec
        self._inner = rec.inner.perception

    def latest(self, kind: DetectionKind) -> Detection | None:
        rec = self._rec
        key = "det/" + kind._value_
        try:
            det = self._inner.latest(kind)
        except Exception as exc:
            rec.note_error(key, exc)
            raise
        if rec.seen.get(key, _UNSEEN) is not det:
            rec.note(key, det, encode_detection)
        return det

    def enable(self, kind: DetectionKind, enabled: bool) -> None:
        self._rec.output("perception.enable", [kind.value, bool(enabled)])
        self._inner.enable(kind, enabled)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class _MotionProxy:
    def __init__(self, rec: RecordingVehicle) -> None:
        self._rec = rec
        self._inner = rec.inner.motion

    def request(self, request: MotionRequest) -> None:
        self._rec.output("motion.request", encode_request(request))
        self._inner.request(request)

    def cancel(self, requester: str) -> None:
        self._rec.output("motion.cancel", requester)
        self._inner.cancel(requester)

    def active_requests(self) -> list[MotionRequest]:
        rec = self._rec
        try:
            active = self._inner.active_requests()
        except Exception as exc:
            rec.note_error("active_requests", exc)
            raise
        rec.note("active_requests", active, _encode_requests)
        return active


def _encode_goal_status(status: ArmGoalStatus | None) -> dict[str, Any] | None:
    return None if status is None else asdict(status)


def decode_goal_status(raw: Mapping[str, Any] | None) -> ArmGoalStatus | None:
    return None if raw is None else ArmGoalStatus(**raw)


class _ArmProxy:
    def __init__(self, rec: RecordingVehicle) -> None:
        self._rec = rec
        self._inner = rec.inner.arm

    def state(self) -> ArmState:
        rec = self._rec
        try:
            state = self._inner.state()
        except Exception as exc:
            rec.note_error("arm", exc)
            raise
        if rec.seen.get("arm", _UNSEEN) is not state:
            rec.note("arm", state, encode_arm)
        return state

    def request_joint_velocities(self, qdot_radps: Any, requester: str) -> None:
        self._rec.output("arm.request_joint_velocities", [_arr(qdot_radps), requester])
        self._inner.request_joint_velocities(qdot_radps, requester)

    def set_jaw(self, closed: bool) -> None:
        self._rec.output("arm.set_jaw", bool(closed))
        self._inner.set_jaw(closed)

    def set_zero(self) -> None:
        self._rec.output("arm.set_zero", None)
        self._inner.set_zero()

    def request_tool(self, target_base_m: Any, requester: str, jaw_angle_rad: float | None = None) -> None:
        self._rec.output("arm.request_tool", [_arr(target_base_m), requester,
                                              None if jaw_angle_rad is None else float(jaw_angle_rad)])
        self._inner.request_tool(target_base_m, requester, jaw_angle_rad=jaw_angle_rad)

    def request_joints(self, q_rad: Any, requester: str) -> None:
        self._rec.output("arm.request_joints", [_arr(q_rad), requester])
        self._inner.request_joints(q_rad, requester)

    def goal_status(self, requester: str) -> Any:
        status = self._inner.goal_status(requester)
        self._rec.note("arm.goal_status", status, _encode_goal_status)
        return status

    def config(self) -> Any:
        return self._inner.config()         # the arm's description: static, not recorded

    def camera_calibration(self) -> Any:
        T = self._inner.camera_calibration()
        if self._rec.seen.get("arm.camera_calibration", _UNSEEN) is not T:
            self._rec.note("arm.camera_calibration", T, _arr)
        return T

    def calibrate_camera(self, since_s: float) -> Any:
        self._rec.output("arm.calibrate_camera", float(since_s))
        T = self._inner.calibrate_camera(since_s)
        self._rec.note("arm.camera_calibration", T, _arr)
        return T


class RecordingVehicle:
    """Wraps a vehicle's behaviour side and records what the tree reads and sends, per segment.

    Everything else (``advance``, ``truth``, ``inject``...) is forwarded to the wrapped vehicle; ``advance``
    also closes the current segment (through ``on_advance``, set by the :class:`Recorder`).
    """

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.segment = Segment(0)
        self.seen: dict[str, Any] = {}     # the object each key's last read returned (this segment or before)
        self.now: Any = _UNSEEN            # the clock's last value read in this segment
        self.on_advance: Callable[[], None] | None = None
        self.clock = _ClockProxy(self)
        self.navigation = _NavigationProxy(self)
        self.perception = _PerceptionProxy(self)
        self.motion = _MotionProxy(self)
        self.arm = _ArmProxy(self)

    # -- recording ----------------------------------------------------------------------------------
    def note(self, key: str, obj: Any, encode: Callable[[Any], Any]) -> None:
        """Record that a read of ``key`` returned ``obj`` (``encode(obj)`` is its plain form). Nothing is
        stored when it is the very object last seen before this segment (a detection not renewed since):
        the replay carries the last recorded value forward."""
        seg = self.segment
        seen = self.seen
        entries = seg.reads.get(key)
        if entries is None:
            if seen.get(key, _UNSEEN) is obj:    # (before this segment: within it the proxies check)
                return
            seen[key] = obj
            seg.reads[key] = [[len(seg.outputs), encode(obj)]]
            return
        seen[key] = obj
        value = encode(obj)
        if entries[-1][1] != value:
            entries.append([len(seg.outputs), value])

    def note_error(self, key: str, exc: BaseException) -> None:
        error = encode_error(exc)
        self.note(key, object(), lambda _: error)   # a fresh object: never taken as unchanged

    def output(self, method: str, args: Any) -> None:
        self.segment.outputs.append([method, args])

    def new_segment(self) -> None:
        self.segment = Segment(self.segment.index + 1)
        self.now = _UNSEEN

    @property
    def segment_empty(self) -> bool:
        seg = self.segment
        return not (seg.reads or seg.outputs or seg.faults)

    # -- the vehicle ----------------------------------------------------------------------------------
    def events(self) -> list[Event]:
        events = list(self.inner.events())
        seg = self.segment
        entry = [len(seg.outputs), [encode_event(e) for e in events] if events else []]
        entries = seg.reads.get("events")
        if entries is None:
            seg.reads["events"] = [entry]
        else:
            entries.append(entry)
        return events

    def docked(self) -> bool:
        docked = bool(self.inner.docked())
        self.note("docked", docked, bool)
        return docked

    def advance(self, dt_s: float) -> None:
        if self.on_advance is not None:
            self.on_advance()
        self.inner.advance(dt_s)

    def safe_stop(self) -> None:
        self.output("safe_stop", None)
        fn = getattr(self.inner, "safe_stop", None)
        if callable(fn):
            fn()

    def surface(self) -> None:
        self.output("surface", None)
        fn = getattr(self.inner, "surface", None)
        if callable(fn):
            fn()

    def inject(self, fault: Any) -> None:
        describe = getattr(fault, "describe", None)
        self.segment.faults.append(describe() if callable(describe) else {"fault": str(fault)})
        self.inner.inject(fault)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


# ---------------------------------------------------------------------------------------------------------
# Sinks


_MCAP_MAGIC = b"\x89MCAP0\r\n"
# A Message record: opcode 0x05, record length, channel id, sequence, log time, publish time, then the data.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_OPCODE = 0x05
_MESSAGE_FIXED = 2 + 4 + 8 + 8
_MESSAGE_HEAD_SIZE = _MESSAGE_HEAD.size
_pack_head = _MESSAGE_HEAD.pack
_crc32 = zlib.crc32
_NO_MESSAGE_NS = 1 << 64


class LogWriteError(OSError):
    """The log file could not be written (a full disk, say): the run stops; the file holds the run up to
    its last complete segment, as a killed run's does."""


class McapSink:
    """Writes JSON messages to an MCAP file (``json`` message encoding, unchunked).

    The file is what ``mcap.writer.Writer(use_chunking=False, compression=NONE)`` writes, byte for byte
    (header, schemas, channels, metadata, messages; at the end the data end and a summary with the schemas,
    channels, statistics, metadata index and summary offsets, and the footer), but a message is one
    fixed-size header and its data: the library's writer builds every record in a buffer of its own
    through a dozen Python calls, which was the largest part of writing a tick. The rare records are
    written with the library's record classes.

    Records are kept in memory until :meth:`flush`, which hands them to the operating system: copied into
    a shared mapping of the file, without a system call (:mod:`iauv.tools.appendfile`; one ``os.writev``
    where the file cannot be mapped); the recorder flushes after every segment. What a flush has written
    is in the kernel's page cache: a SIGKILL of the process after it loses nothing of it (a power cut may,
    as with any file not synced). A killed run's file ends in zero bytes where its last window of the
    mapping was not written (:func:`iauv.tools.logcheck.content_size` finds the end).
    """

    def __init__(self, path: str | Path) -> None:

        self.path = Path(path)
        self._out = open_append(self.path)     # a shared mapping of the file where it can be (appendfile.py)
        # Unchunked: every message goes to the file at the next flush, and the file is flushed after every
        # segment, so a killed run loses at most the segment in progress (chunks would hold messages back).
        self._parts: list[bytes] = []           # records not yet handed to the file
        self._offset = 0                        # the file's size once they are
        self._flushed = 0                       # the file's size now
        builder = RecordBuilder()
        Header(profile="", library="iauv").write(builder)
        self._schemas: list[Any] = []
        self._channel_records: list[Any] = []
        self._channels: dict[str, int] = {}
        for topic in TOPICS:
            self._add_channel(builder, topic, topic.strip("/").replace("/", "."), "jsonschema",
                              json.dumps(SCHEMAS[topic]).encode(), "json")
        self._crc = 0                           # CRC-32 of every byte so far, for the data end record
        self._write(_MCAP_MAGIC)
        self._write(builder.end())
        self._metadata_index: list[Any] = []
        self._counts: dict[int, int] = {}       # messages per channel, in the order of their first message
        self._start_ns = _NO_MESSAGE_NS         # the earliest message time (none yet)
        self._end_ns = 0
        self._sequence = 0
        self.closed = False
        self.failed: OSError | None = None      # the write that failed: nothing more is written

    def _add_channel(self, builder: Any, topic: str, schema_name: str, schema_encoding: str,
                     schema_data: bytes, message_encoding: str) -> None:

        record = Schema(id=len(self._schemas) + 1, name=schema_name, encoding=schema_encoding,
                        data=schema_data)
        record.write(builder)
        self._schemas.append(record)
        channel = Channel(id=len(self._channel_records) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=record.id, metadata={})
        channel.write(builder)
        self._channel_records.append(channel)
        self._channels[topic] = channel.id

    def add_channel(self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes,
                    message_encoding: str) -> None:
        """Add a channel (and its schema) for further messages: ``tools/foxglove_channels.py``'s."""

        builder = RecordBuilder()
        self._add_channel(builder, topic, schema_name, schema_encoding, schema_data, message_encoding)
        self._write(builder.end())

    def metadata(self, name: str, data: Mapping[str, str]) -> None:

        builder = RecordBuilder()
        Metadata(name=name, metadata=dict(data)).write(builder)
        record = builder.end()
        self._metadata_index.append(MetadataIndex(offset=self._offset, length=len(record), name=name))
        self._write(record)
        self.flush()

    def write(self, topic: str, t_s: float, message: Mapping[str, Any] | bytes) -> None:
        """Write one message (plain data, or its JSON bytes)."""
        self._message(self._channels[topic], int(round(t_s * 1e9)) if t_s > 0.0 else 0,
                      message if type(message) is bytes else _json(message))

    def _message(self, channel: int, stamp_ns: int, data: bytes) -> None:
        # (This runs for every message: a few thousand per minute of mission; kept to one pass.)
        self._sequence = sequence = self._sequence + 1
        size = len(data)
        head = _pack_head(_MESSAGE_OPCODE, _MESSAGE_FIXED + size, channel, sequence, stamp_ns, stamp_ns)
        self._crc = _crc32(data, _crc32(head, self._crc))
        self._parts += (head, data)
        self._offset += _MESSAGE_HEAD_SIZE + size
        counts = self._counts
        counts[channel] = counts.get(channel, 0) + 1
        if stamp_ns < self._start_ns:
            self._start_ns = stamp_ns
        if stamp_ns > self._end_ns:
            self._end_ns = stamp_ns

    def checkpoint(self) -> None:
        """Write the CRC-32 of every byte so far, so that a log cut short is checked up to here (the JSON
        ``{"offset": ..., "crc": ...}``, formatted directly: this runs after every segment)."""
        self._message(self._channels[TOPIC_CHECK], self._end_ns,
                      b'{"offset":%d,"crc":%d}' % (self._offset, self._crc))

    def end_segment(self) -> None:
        """The end of a segment: its checkpoint, then everything written handed to the file."""
        self.checkpoint()
        self.flush()

    def _write(self, data: bytes) -> None:
        self._crc = zlib.crc32(data, self._crc)
        self._parts.append(data)
        self._offset += len(data)

    def flush(self) -> None:
        """Hand every record written so far to the file: one copy into its mapping, or one system call."""
        parts = self._parts
        if not parts:
            return
        self._parts = []
        if self.failed is not None:
            return                              # (the run is stopping: what it still writes is dropped)
        size = self._offset - self._flushed
        self._flushed = self._offset
        try:
            self._out.append(parts, size)
        except OSError as exc:
            self.failed = exc
            raise LogWriteError(exc.errno, f"cannot write the log '{self.path}': {exc.strerror or exc}; it "
                                           f"holds the run up to its last complete tick") from None

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            if self.failed is None:
                self._finish()
                self.flush()
        finally:
            self._out.close()

    def _finish(self) -> None:

        builder = RecordBuilder()
        DataEnd(data_section_crc=self._crc).write(builder)   # MCAP's data section CRC
        self._write(builder.end())
        summary_start = self._offset
        summary = RecordBuilder()
        offsets = []

        def group(opcode: Opcode, records: Sequence[Any]) -> None:
            begin = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=summary.count - begin))

        statistics = Statistics(message_count=sum(self._counts.values()), schema_count=len(self._schemas),
                                channel_count=len(self._channel_records), attachment_count=0,
                                metadata_count=len(self._metadata_index), chunk_count=0,
                                message_start_time=self._start_ns if self._counts else 0,
                                message_end_time=self._end_ns,
                                channel_message_counts=dict(self._counts))
        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channel_records)
        group(Opcode.STATISTICS, [statistics])
        group(Opcode.CHUNK_INDEX, [])
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_index)
        summary_offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(data)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
                         crc)
        self._write(data)
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
               summary_crc=crc).write(builder)
        self._write(builder.end())
        self._write(_MCAP_MAGIC)


# ---------------------------------------------------------------------------------------------------------
# The recorder


def node_paths(nodes: Sequence[Behaviour]) -> list[str]:
    """Slash-separated names from the root; a repeated sibling name gets ``#2``, ``#3``..."""
    index = {id(n): i for i, n in enumerate(nodes)}
    paths: list[str] = []
    seen: dict[str, int] = {}
    for node in nodes:
        parent = node.parent
        if parent is None or id(parent) not in index:
            base = node.name
        else:
            base = f"{paths[index[id(parent)]]}/{node.name}"
        count = seen.get(base, 0) + 1
        seen[base] = count
        paths.append(base if count == 1 else f"{base}#{count}")
    return paths


def preorder(root: Behaviour) -> list[Behaviour]:
    out = [root]
    for child in root.children:
        out.extend(preorder(child))
    return out


def describe_tree(runner: Any) -> list[dict[str, Any]]:
    """The tree as plain data: one entry per node in pre-order."""
    nodes = preorder(runner.root)
    paths = node_paths(nodes)
    index = {id(n): i for i, n in enumerate(nodes)}
    phases = {id(node): name for node, name in runner.tree.phases}
    sources = runner.tree.sources
    top = Path(runner.mission.file).resolve().parent
    out = []
    for i, node in enumerate(nodes):
        spec = sources.get(id(node))
        source = None
        if spec is not None:
            file = getattr(spec, "file", None)
            parts = [_relative_to(file, top) if file else None,
                     getattr(spec, "line", None), getattr(spec, "column", None)]
            source = ":".join(str(p) for p in parts if p is not None) or None
        out.append({"index": i, "name": node.name, "path": paths[i],
                    "parent": index.get(id(node.parent)) if node.parent is not None else None,
                    "class": type(node).__name__, "phase": phases.get(id(node)), "source": source})
    return out


def _relative_to(file: str | Path, top: Path) -> str:
    """A mission file's path relative to the mission's folder (logs carry no absolute paths)."""
    path = Path(file).resolve()
    try:
        return path.relative_to(top).as_posix()
    except ValueError:
        return path.name


def _mission_texts(mission: Any) -> dict[str, str]:
    """The mission file and its includes, keyed by their path relative to the mission's folder."""
    top = Path(mission.file).resolve().parent
    texts = {}
    for name in [mission.file, *[f for f in mission.files if f != mission.file]]:
        texts[_relative_to(name, top)] = Path(name).resolve().read_text(encoding="utf-8")
    return texts


class Recorder:
    """The runner observer that turns segments into log messages (and keeps them when ``keep``)."""

    def __init__(self, runner: Any, vehicle: RecordingVehicle, *, sink: McapSink | None = None,
                 metadata: Mapping[str, Any] | None = None, keep: bool = True,
                 on_segment: Callable[[], None] | None = None, truth_period_s: float = 1.0) -> None:
        self.runner = runner
        # Called as listener(message, segment, truth) after each segment is written, before the flush
        # (the Foxglove channels of tools/foxglove_channels.py).
        self.listeners: list[Callable[[Mapping[str, Any], Segment, Any], None]] = []
        self.truth_period_s = float(truth_period_s)
        self._next_truth_s = -float("inf")
        self.on_segment = on_segment
        self.vehicle = vehicle
        self.sink = sink
        self.keep = keep
        self.nodes = preorder(runner.root)
        self.tree = describe_tree(runner)
        self.metadata = dict(metadata or {})
        self.segments: list[dict[str, Any]] = []   # (inputs, truth, tick) messages when keep
        self.stop_requested: str | None = None
        self._last_status = [py_trees.common.Status.INVALID] * len(self.nodes)
        self._failures = 0
        self._blackboard: dict[str, tuple[Any, Any]] = {}
        self._prefix = runner.context.namespace + "/"
        self._last_t_s = 0.0
        truth_fn = getattr(vehicle.inner, "truth", None)
        self._truth_fn = truth_fn if callable(truth_fn) else None
        self.closed = False
        self._header_written = False
        vehicle.on_advance = self._on_advance

    def write_header(self) -> None:
        """Write the metadata and the tree (done before the first segment at the latest)."""
        if self._header_written:
            return
        self._header_written = True
        if self.sink is not None:
            self.sink.metadata("iauv", {k: v if isinstance(v, str) else json.dumps(v)
                                        for k, v in self.metadata.items()})
            self.sink.write(TOPIC_TREE, 0.0, {"nodes": self.tree})
            self.sink.flush()

    # -- observer -----------------------------------------------------------------------------------
    def __call__(self, info: Any) -> None:
        self._flush("tick", tick=info.tick, t_s=info.t_s, phase=info.phase)
        if self.stop_requested is not None:
            raise RunInterrupted(self.stop_requested)

    def _on_advance(self) -> None:
        # After the tree has stopped, the runner steps the vehicle while it finishes cleanups: each step
        # is a segment of its own. (Between a tick's flush and its advance nothing is read or sent.)
        seg = self.vehicle.segment
        if seg.reads or seg.outputs or seg.faults:
            self._flush("cleanup", tick=None, t_s=self._now(), phase=None)

    def _now(self) -> float:
        try:
            return float(self.vehicle.inner.clock.now_s())
        except Exception:  # a clock that cannot be read any more: keep the last stamp
            return self._last_t_s

    def _tree_side(self) -> tuple[list[list[Any]], list[dict[str, Any]], dict[str, Any]]:
        """The node status changes, the new failures and the changed blackboard keys since the last call."""
        changes = []
        statuses = list(map(_status_of, self.nodes))
        last = self._last_status
        if statuses != last:                  # (list equality: identity first, and statuses are enums)
            changes = [[i, status._name_]
                       for i, (status, before) in enumerate(zip(statuses, last, strict=True))
                       if status is not before]
            self._last_status = statuses
        new = []
        failures = self.runner.report.failures
        if len(failures) != self._failures:
            new = [{"node": f.node, "reason": f.reason, "message": f.message, "t_s": f.t_s}
                   for f in failures[self._failures:]]
            self._failures = len(failures)
        bb = {}
        storage = py_trees.blackboard.Blackboard.storage
        if storage:
            prefix = self._prefix
            known = self._blackboard
            for key, value in storage.items():
                if key.startswith(prefix):
                    name = key[len(prefix):]
                    if type(value) in _SCALARS:
                        seen = (type(value), value)
                    else:
                        seen = (None, _json(_plain(value)))
                    if known.get(name, _UNSEEN) != seen:
                        known[name] = seen
                        bb[name] = _plain(value)
        return changes, new, bb

    def _flush(self, kind: str, *, tick: int | None, t_s: float, phase: str | None,
               extra: Mapping[str, Any] | None = None) -> None:
        if not self._header_written:
            self.write_header()
        seg = self.vehicle.segment
        self._last_t_s = t_s
        truth = None
        if self._truth_fn is not None and (t_s >= self._next_truth_s - 1e-9 or kind == "end"):
            self._next_truth_s = t_s + self.truth_period_s
            try:
                truth = self._truth_fn()
            except Exception as exc:  # the truth is for analysis; never let it break a run
                truth = encode_error(exc)
        status, failures, blackboard = self._tree_side()
        msg = {"segment": seg.index, "kind": kind, "tick": tick, "t_s": t_s, "phase": phase, "status": status,
               "failures": failures, "blackboard": blackboard, "outputs": seg.outputs, "faults": seg.faults}
        if extra:
            msg.update(extra)
        sink = self.sink
        if sink is not None:
            if truth is not None:
                sink.write(TOPIC_TRUTH, t_s, {"segment": seg.index, "truth": truth})
            msg["reads"] = seg.reads          # one message per segment: the inputs ride with the tick
            sink.write(TOPIC_TICK, t_s, _json(msg))
            del msg["reads"]
        for listener in self.listeners:
            listener(msg, seg, truth)
        if sink is not None:
            sink.end_segment()                # the segment's checkpoint, and the flush
        if self.keep:
            self.segments.append({"inputs": {"segment": seg.index, "reads": seg.reads}, "truth": truth,
                                  "tick": msg})
        self.vehicle.new_segment()
        if self.on_segment is not None:
            self.on_segment()

    def close(self, result: Any = None, *, status: str | None = None) -> None:
        """Write the end segment (the runner's final halts, cleanups and safe stop) and close the log."""
        if self.closed:
            return
        self.closed = True
        self.vehicle.on_advance = None
        try:
            summary = getattr(result, "summary", None)
            final = status or getattr(result, "status", None)
            active = []
            with contextlib.suppress(Exception):
                active = [encode_request(r) for r in self.vehicle.inner.motion.active_requests()]
            extra = {"result": {"status": final, "summary": _plain(summary)}, "active_requests_after": active}
            if getattr(self.runner, "cleanup_tick_limit", None) is not None:
                extra["cleanup_tick_limit"] = self.runner.cleanup_tick_limit   # a signal shortened the stop
            self._flush("end", tick=None, t_s=self._now(), phase=None, extra=extra)
        finally:
            if self.sink is not None:
                self.sink.close()

    @property
    def trace(self) -> Trace:
        return Trace(self.tree, [s["tick"] for s in self.segments], [s["truth"] for s in self.segments],
                     metadata=self.metadata)


# ---------------------------------------------------------------------------------------------------------
# A recorded run


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    return copy.deepcopy(rng.bit_generator.state)


#: numpy's bit generators, by the name their state gives: a log names one of these, nothing else of numpy.
BIT_GENERATORS = {"PCG64": np.random.PCG64, "PCG64DXSM": np.random.PCG64DXSM, "MT19937": np.random.MT19937,
                  "Philox": np.random.Philox, "SFC64": np.random.SFC64}


def generator_from_state(state: Mapping[str, Any]) -> np.random.Generator:
    """The generator a recorded state describes (a ``ValueError`` for a state that is not one of numpy's
    bit generators: a log is untrusted input)."""
    cls = BIT_GENERATORS.get(state.get("bit_generator")) if isinstance(state, Mapping) else None
    if cls is None:
        raise ValueError("the run generator's state names no bit generator of numpy")
    bit_generator = cls()
    bit_generator.state = dict(state)
    return np.random.Generator(bit_generator)


def stop_on_signals(recorder: Recorder) -> Any:
    """While inside, SIGINT and SIGTERM ask the run to stop at the next tick boundary (the runner then halts
    the tree, makes the vehicle safe and the recorder closes the log); a further signal shortens that clean
    stop without abandoning it (:mod:`iauv.tools.stopping`)."""
    return CleanStop(recorder.runner, target=recorder).signals()


def run_metadata(mission: Any, runner: Any, *, seed: int | None, rng_state: Mapping[str, Any],
                 scenario_path: str | Path | None = None, scenario: Any = None,
                 options: Mapping[str, Any] | None = None,
                 substitutions: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``iauv`` metadata record of a log: what a replay needs to rebuild the run (the mission's texts,
    the seed and the run generator's state before the tree was built, the scenario, the runner's
    configuration); ``faults`` is filled in when the run starts."""
    scenario_text = None
    if scenario_path is not None:
        scenario_text = Path(scenario_path).read_text(encoding="utf-8")
    return {
        "format_version": str(LOG_FORMAT_VERSION),
        "mission_name": mission.name,
        "mission_file": Path(mission.file).name,
        "mission_texts": _mission_texts(mission),
        "mission_parameters": _plain(mission.parameters),
        "seed": seed,
        "scenario_file": None if scenario_path is None else str(scenario_path),
        "scenario_text": scenario_text,
        "scenario_name": getattr(scenario, "name", None),
        "options": _plain(dict(options or {})),
        "rng_state": _plain(dict(rng_state)),
        "runner": {"tick_rate_hz": runner.tick_rate_hz, "timeout_s": runner.timeout_s,
                   "on_failure": runner.on_failure, "config": runner.config.model_dump()},
        "faults": [],
        "substitutions": sorted(substitutions or ()),
    }


# ---------------------------------------------------------------------------------------------------------
# Reading a log


@dataclass
class RecordedLog:
    """A log as read back: metadata, the tree, and per segment the inputs, truth and tick messages.
    ``complete`` is False when the log ends without its ``end`` segment (a killed run)."""

    metadata: dict[str, Any]
    tree: list[dict[str, Any]]
    inputs: list[dict[str, Any]]
    truths: list[Any]
    ticks: list[dict[str, Any]]
    complete: bool
    path: str | None = None

    @property
    def end(self) -> dict[str, Any] | None:
        return self.ticks[-1] if self.complete else None

    @property
    def trace(self) -> Trace:
        return Trace(self.tree, self.ticks, self.truths, metadata=self.metadata)


def _decode_metadata(data: Mapping[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, text in data.items():
        try:
            out[key] = json.loads(text)
        except ValueError:
            out[key] = text
    return out


def read_log(path: str | Path) -> RecordedLog:
    """Read a log written by :class:`Recorder`; a truncated log is read up to its last complete segment.

    A log is untrusted input: its CRCs, summary and every record are checked (:mod:`iauv.tools.logcheck`),
    and any corruption but a cut at the very end is an :class:`iauv.errors.InputError`."""


    path = Path(path)
    finished, size = logcheck.check_integrity(path)
    metadata: dict[str, Any] = {}
    tree: list[dict[str, Any]] = []
    channels: dict[int, str] = {}
    pending_truth: Any = None
    inputs, truths, ticks = [], [], []
    messages = 0
    expected_messages = None
    checkpoints: list[Any] = []
    declared: set[int] = set()
    with open(path, "rb") as file:
        stream = logcheck.Prefix(file, size)
        reader = StreamReader(stream, record_size_limit=1 << 28, validate_crcs=True)
        good_end = stream.tell()                   # where the last record read ends
        try:
            for record in reader.records:
                good_end = stream.tell()
                if isinstance(record, Channel):
                    declared.add(record.id)
                    if record.topic in TOPICS:     # (the Foxglove channels are for viewers, not replay)
                        channels[record.id] = record.topic
                elif isinstance(record, Statistics):
                    expected_messages = record.message_count
                elif isinstance(record, Metadata) and record.name == "iauv":
                    metadata = _decode_metadata(record.metadata)
                elif isinstance(record, Message):
                    messages += 1
                    topic = channels.get(record.channel_id)
                    if topic is None:
                        if record.channel_id in declared:
                            continue               # a Foxglove channel's message: covered by the CRCs
                        raise logcheck.corrupt(path, "a message on an undeclared channel")
                    if len(record.data) > limits.MAX_LOG_MESSAGE_BYTES:
                        raise logcheck.corrupt(path, f"a {topic} message of {len(record.data)} bytes "
                                                     f"(at most {limits.MAX_LOG_MESSAGE_BYTES})")
                    try:
                        data = orjson.loads(record.data)   # strict: no NaN, infinity or lone surrogates
                    except ValueError:
                        raise logcheck.corrupt(path, f"a {topic} message is not JSON") from None
                    if topic == TOPIC_TREE:
                        if not isinstance(data, dict):
                            raise logcheck.corrupt(path, "the tree message is not a mapping")
                        tree = logcheck.check_tree(data.get("nodes"), path)
                    elif topic == TOPIC_CHECK:
                        checkpoints.append(data)
                    elif topic == TOPIC_TRUTH:
                        pending_truth = data.get("truth") if isinstance(data, dict) else None
                    elif topic == TOPIC_TICK:
                        if not tree:
                            raise logcheck.corrupt(path, "a tick before the tree")
                        logcheck.check_tick(data, len(tree), path)
                        reads = logcheck.check_inputs(data.pop("reads", {}), path)
                        inputs.append({"segment": data.get("segment"), "reads": reads})
                        truths.append(pending_truth)
                        ticks.append(data)
                        pending_truth = None
        except InputError:
            raise
        except Exception as exc:  # noqa: BLE001 - a record the reader cannot read
            at_end = isinstance(exc, EndOfFile) or stream.tell() >= size
            if finished or not at_end:
                raise logcheck.corrupt(path, f"unreadable record ({type(exc).__name__})") from None
            # else a run cut short: the file ends inside its last record -- unless a checkpoint further on
            # shows the log went on after that record's start (its length field damaged, the file not cut)
            if logcheck.goes_on_after(path, good_end, size):
                raise logcheck.corrupt(path, f"the record at byte {good_end} runs past the end of the file, "
                                             f"yet the log goes on after it") from None
    logcheck.check_checkpoints(path, checkpoints)
    if finished and expected_messages is not None and expected_messages != messages:
        raise logcheck.corrupt(path, f"the summary counts {expected_messages} messages, the file holds "
                                     f"{messages}")
    if not tree:
        raise InputError("not an iauv log: no /iauv/tree message", file=str(path))
    logcheck.check_metadata(metadata, path)
    complete = bool(ticks) and ticks[-1].get("kind") == "end"
    return RecordedLog(metadata=metadata, tree=tree, inputs=inputs, truths=truths, ticks=ticks,
                       complete=complete, path=str(path))


# ---------------------------------------------------------------------------------------------------------
# Traces: what tests and tools ask of a run


OUTCOMES = ("SUCCESS", "FAILURE", "HALTED")


class Trace:
    """The tree side of a run, per node: statuses, outcomes, starts, failures, the world.

    Nodes are named by their name (when unique), their phase name, or their path
    (``"Docking mission/Docking attempts/sequence/guard"``).
    """

    def __init__(self, tree: Sequence[Mapping[str, Any]], ticks: Sequence[Mapping[str, Any]],
                 truths: Sequence[Any] = (), *, metadata: Mapping[str, Any] | None = None) -> None:
        self.tree = list(tree)
        self.ticks = list(ticks)
        self.truths = list(truths)
        self.metadata = dict(metadata or {})
        self.paths = [n["path"] for n in self.tree]
        self._history: list[list[tuple[int, str]]] = [[] for _ in self.tree]   # (segment, status)
        for seg, msg in enumerate(self.ticks):
            for index, status in msg.get("status", ()):
                if 0 <= index < len(self._history):
                    self._history[index].append((seg, status))

    # -- nodes ----------------------------------------------------------------------------------------
    def index(self, node: str) -> int:
        if node in self.paths:
            return self.paths.index(node)
        by_phase = [i for i, n in enumerate(self.tree) if n.get("phase") == node]
        by_name = [i for i, n in enumerate(self.tree) if n["name"] == node]
        matches = by_phase or by_name
        if len(matches) == 1:
            return matches[0]
        if not matches:
            raise KeyError(f"no node '{node}' in the tree; nodes: {', '.join(self.paths)}")
        raise KeyError(f"'{node}' names {len(matches)} nodes; use a path: "
                       f"{', '.join(self.paths[i] for i in matches)}")

    def transitions(self, node: str) -> list[str]:
        """Every status the node took, in order (``RUNNING``, ``SUCCESS``, ``FAILURE``, ``INVALID``)."""
        return [s for _, s in self._history[self.index(node)]]

    def statuses(self, node: str) -> list[str]:
        """The node's status sequence with resets dropped and halts named: ``["RUNNING", "HALTED",
        "RUNNING", "SUCCESS"]``."""
        out = []
        previous = "INVALID"
        for status in self.transitions(node):
            if status == "INVALID":
                if previous == "RUNNING":
                    out.append("HALTED")
            else:
                out.append(status)
            previous = status
        return out

    def timed_statuses(self, node: str) -> list[tuple[float | None, str]]:
        """:meth:`statuses` with the mission time of each: ``[(11.6, "RUNNING"), (14.6, "FAILURE")]``."""
        out = []
        previous = "INVALID"
        for seg, status in self._history[self.index(node)]:
            t_s = self.ticks[seg].get("t_s")
            if status == "INVALID":
                if previous == "RUNNING":
                    out.append((t_s, "HALTED"))
            else:
                out.append((t_s, status))
            previous = status
        return out

    def outcomes(self, node: str) -> list[str]:
        """How each run of the node ended: SUCCESS, FAILURE or HALTED."""
        return [s for s in self.statuses(node) if s in OUTCOMES]

    def reached(self, node: str) -> bool:
        return bool(self.statuses(node))

    def starts(self, node: str) -> int:
        """How many times the node started (entered RUNNING, or finished in the tick it started)."""
        count = 0
        previous = "INVALID"
        for status in self.transitions(node):
            if status == "RUNNING" and previous != "RUNNING":
                count += 1
            elif status in ("SUCCESS", "FAILURE") and previous in ("INVALID", "SUCCESS", "FAILURE"):
                count += 1
            previous = status
        return count

    attempts = starts

    def first_time_s(self, node: str, status: str = "RUNNING") -> float | None:
        for seg, s in self._history[self.index(node)]:
            if s == status:
                return self.ticks[seg].get("t_s")
        return None

    # -- run ------------------------------------------------------------------------------------------
    @property
    def failures(self) -> list[dict[str, Any]]:
        return [f for msg in self.ticks for f in msg.get("failures", ())]

    @property
    def failure_reasons(self) -> list[str]:
        return [f["reason"] for f in self.failures]

    @property
    def last_failure(self) -> dict[str, Any] | None:
        failures = self.failures
        return failures[-1] if failures else None

    @property
    def end(self) -> Mapping[str, Any] | None:
        return self.ticks[-1] if self.ticks and self.ticks[-1].get("kind") == "end" else None

    @property
    def status(self) -> str | None:
        """SUCCESS, FAILURE, INTERRUPTED, or None for a log that ends before the run did."""
        end = self.end
        return None if end is None else end.get("result", {}).get("status")

    @property
    def world(self) -> Any:
        """The simulator's true state at the end (or at the last recorded segment)."""
        for truth in reversed(self.truths):
            if truth is not None:
                return truth
        return None

    @property
    def faults(self) -> list[tuple[float, dict[str, Any]]]:
        return [(msg.get("t_s"), f) for msg in self.ticks for f in msg.get("faults", ())]

    def outputs(self, method: str | None = None) -> list[tuple[float, str, Any]]:
        return [(msg.get("t_s"), m, args) for msg in self.ticks for m, args in msg.get("outputs", ())
                if method is None or m == method]

    @property
    def safe_at_end(self) -> bool:
        """The run ended with ``safe_stop`` and no motion request left active on the vehicle."""
        end = self.end
        if end is None:
            return False
        stopped = any(m == "safe_stop" for m, _ in end.get("outputs", ()))
        return stopped and not end.get("active_requests_after")

    def coverage(self) -> dict[str, set[str]]:
        """Per node path: the outcomes seen ({} entry: the node ran but never ended)."""
        out: dict[str, set[str]] = {}
        for i, path in enumerate(self.paths):
            statuses = self.statuses(path) if self._history[i] else []
            if statuses:
                out[path] = {s for s in statuses if s in OUTCOMES}
        return out

    # -- assertions with readable messages ----------------------------------------------------------
    def assert_reached(self, node: str) -> None:
        if not self.reached(node):
            ran = [p for p in self.paths if self.reached(p)]
            raise AssertionError(f"node '{node}' never ran; nodes that ran: {', '.join(ran) or 'none'}")

    def assert_not_reached(self, node: str) -> None:
        if self.reached(node):
            raise AssertionError(f"node '{node}' ran: {self.statuses(node)}")

    def assert_statuses(self, node: str, expected: Sequence[str]) -> None:
        got = self.statuses(node)
        if got != list(expected):
            raise AssertionError(f"node '{node}': statuses {got}, expected {list(expected)}")

    def assert_failure(self, reason: str, *, last: bool = False) -> None:
        reasons = self.failure_reasons
        ok = (reasons[-1] == reason) if last and reasons else (reason in reasons and not last)
        if not ok:
            what = "last failure reason" if last else "failure reason"
            raise AssertionError(f"expected {what} {reason}; failures: {reasons or 'none'}")

    def assert_attempts(self, node: str, count: int) -> None:
        got = self.starts(node)
        if got != count:
            raise AssertionError(f"node '{node}' started {got} times, expected {count}")
