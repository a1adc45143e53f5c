"""The run recorder: what a log holds, that recording leaves the run unchanged, per-tick flushing, the
exact encodings, and a clean end on SIGTERM."""

from __future__ import annotations

import errno
import json
import mmap
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from slow_run import start_slow_run, wait_for_tick

from iauv.executive.loader import parse_mission
from iauv.tools import appendfile, recorder
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.recorder import (
    TOPIC_TICK,
    TOPIC_TREE,
    TOPIC_TRUTH,
    decode_arm,
    decode_detection,
    decode_navigation,
    decode_request,
    encode_arm,
    encode_detection,
    encode_navigation,
    encode_request,
    read_log,
)
from iauv.tools.replay import replay
from iauv.vehicles.hal import (
    ArmState,
    Detection,
    DetectionKind,
    LandmarkEstimate,
    MotionRequest,
    NavigationEstimate,
    Priority,
    RequestKind,
)

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"

BLACKBOARD = """\
mission: blackboard
tree:
  name: root
  sequence:
    - set_blackboard: {key: plan.step, value: 1}
    - wait: {duration_s: 0.3}
    - set_blackboard: {key: plan.step, value: 2}
    - wait: {duration_s: 0.3}
"""


def recorded_dock(seed, log_path=None, **kwargs):
    run = assemble(RunSpec(DOCK, seed=seed, perception="model", log_path=log_path, keep_trace=True,
                           **kwargs))
    return run, run.run()


def test_recording_leaves_the_run_unchanged():
    plain = assemble(RunSpec(DOCK, seed=4, perception="model")).run()
    _, logged = recorded_dock(4)
    for key in ("status", "ticks", "sim_time_s", "failures", "phases", "dockings"):
        assert logged.summary[key] == plain.summary[key], key
    assert logged.summary["world"]["vehicle"] == plain.summary["world"]["vehicle"]


def test_a_log_holds_the_mission_texts_the_options_and_one_segment_per_tick(tmp_path):
    path = tmp_path / "dock.mcap"
    _, result = recorded_dock(2, path)
    log = read_log(path)
    meta = log.metadata
    assert log.complete
    assert meta["mission_name"] == "dock" and meta["seed"] == 2
    assert meta["mission_texts"]["dock.yaml"] == DOCK.read_text(encoding="utf-8")
    assert meta["mission_texts"]["lib/docking.yaml"] == (DOCK.parent / "lib" / "docking.yaml").read_text()
    assert meta["options"] == {"perception": "model"}
    assert meta["runner"]["tick_rate_hz"] == 10.0 and "watchdogs" in meta["runner"]["config"]
    assert meta["rng_state"]["bit_generator"] == "PCG64"
    paths = [n["path"] for n in log.tree]
    assert paths[0] == "Docking mission"
    assert "Docking mission/Docking attempts/sequence/guard/timeout/home" in paths
    assert {n["phase"] for n in log.tree} >= {"Mapping", "Approach", "Homing", "Push"}
    ticks = [m for m in log.ticks if m["kind"] == "tick"]
    assert len(ticks) == result.summary["ticks"]
    assert [m["tick"] for m in ticks] == list(range(1, len(ticks) + 1))
    assert log.ticks[-1]["kind"] == "end" and log.ticks[-1]["result"]["status"] == result.status
    # Every tick read the navigation estimate (the watchdog does) and the clock.
    assert all("nav" in seg["reads"] and "now" in seg["reads"] for seg in log.inputs[:-1])
    requesters = {args["requester"] for m in log.ticks for method, args in m["outputs"]
                  if method == "motion.request"}
    # Every request came from a node of the tree, homing and pushing among them.
    assert requesters <= {n["name"] for n in log.tree} and {"home", "push"} <= requesters
    # The truth is sampled every second of mission time.
    stamps = [m["t_s"] for m, truth in zip(log.ticks, log.truths, strict=True) if truth is not None]
    assert np.allclose(np.diff(stamps[:-1]), 1.0, atol=1e-6)


def test_the_log_opens_as_plain_mcap_with_json_channels(tmp_path):
    from mcap.reader import make_reader

    path = tmp_path / "dock.mcap"
    recorded_dock(1, path, timeout_s=3.0)
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        topics = {c.topic: c.message_encoding for c in summary.channels.values()}
        assert topics[TOPIC_TREE] == topics[TOPIC_TICK] == topics[TOPIC_TRUTH] == "json"
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        first = next(reader.iter_messages(topics=[TOPIC_TICK]))
    assert json.loads(metadata["iauv"]["seed"]) == 1
    assert json.loads(first[2].data)["tick"] == 1


def test_the_sink_writes_what_the_mcap_library_writes_byte_for_byte(tmp_path):
    from mcap.writer import CompressionType, Writer

    from iauv.tools.log_schemas import SCHEMAS
    from iauv.tools.recorder import TOPICS, McapSink

    messages = [(TOPIC_TREE, 0.0, b'{"nodes":[]}'), (TOPIC_TRUTH, 0.0, b'{"truth":1}'),
                (TOPIC_TICK, 0.1, b'{"tick":1}'), ("/log", 0.1, b"\x08\x01"),
                (TOPIC_TICK, 0.2, b'{"tick":2}'), (TOPIC_TRUTH, 0.2, b'{"truth":2}'),
                (TOPIC_TICK, 0.15, b"{}")]
    sink = McapSink(tmp_path / "ours.mcap")
    sink.add_channel("/log", "foxglove.Log", "protobuf", b"descriptor", "protobuf")
    sink.metadata("iauv", {"seed": "1", "mission_name": "dock"})
    for topic, t_s, data in messages:
        sink.write(topic, t_s, data)
        sink.flush()
    sink.close()
    with open(tmp_path / "library.mcap", "wb") as stream:
        writer = Writer(stream, compression=CompressionType.NONE, use_chunking=False, enable_data_crcs=True)
        writer.start(profile="", library="iauv")
        channels = {}
        for topic in TOPICS:
            schema = writer.register_schema(name=topic.strip("/").replace("/", "."), encoding="jsonschema",
                                            data=json.dumps(SCHEMAS[topic]).encode())
            channels[topic] = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
        schema = writer.register_schema(name="foxglove.Log", encoding="protobuf", data=b"descriptor")
        channels["/log"] = writer.register_channel(topic="/log", message_encoding="protobuf",
                                                   schema_id=schema)
        writer.add_metadata("iauv", {"seed": "1", "mission_name": "dock"})
        for sequence, (topic, t_s, data) in enumerate(messages, 1):
            stamp = int(round(t_s * 1e9))
            writer.add_message(channels[topic], log_time=stamp, publish_time=stamp, data=data,
                               sequence=sequence)
        writer.finish()
    assert (tmp_path / "ours.mcap").read_bytes() == (tmp_path / "library.mcap").read_bytes()


@pytest.mark.parametrize("how", ["writev", "joined", "short", "small windows"])
def test_the_sink_writes_the_same_file_mapped_and_with_writev_and_after_short_writes(tmp_path, monkeypatch,
                                                                                     how):
    """A segment's records are copied into a shared mapping of the file (tools/appendfile.py); where the
    file is not mapped they go in one ``os.writev``, or are joined and written where there is none, and a
    write that takes only part of them is finished with further writes. Records that cross from one
    window of the mapping into the next are split between them. The file is the same in every case."""

    def write_all(path):
        sink = recorder.McapSink(path)
        sink.add_channel("/log", "foxglove.Log", "protobuf", b"descriptor", "protobuf")
        sink.metadata("iauv", {"seed": "1"})
        for i in range(60):
            sink.write(TOPIC_TICK, 0.1 * i, b'{"tick":%d}' % i)
            sink.write("/log", 0.1 * i, b"\x08\x01" * (7 * i + 1))
            sink.end_segment()
        sink.close()
        return path.read_bytes()

    reference = write_all(tmp_path / "mapped.mcap")
    if how == "small windows":
        monkeypatch.setattr(appendfile, "WINDOW_BYTES", mmap.ALLOCATIONGRANULARITY)
        assert len(reference) > 2 * mmap.ALLOCATIONGRANULARITY
    else:
        monkeypatch.setattr(recorder, "open_append", appendfile.open_writev)
    if how == "joined":
        monkeypatch.setattr(appendfile, "_writev", None)
    elif how == "short":
        calls = []

        def first_buffer_only(fd, parts):
            calls.append(len(parts))
            return os.write(fd, parts[0][: max(1, len(parts[0]) // 2)])

        monkeypatch.setattr(appendfile, "_writev", first_buffer_only)
    assert write_all(tmp_path / f"{how}.mcap") == reference
    if how == "short":
        assert calls and max(calls) > 1
    from mcap.reader import make_reader

    with open(tmp_path / f"{how}.mcap", "rb") as stream:
        topics = [channel.topic for _, channel, _ in make_reader(stream).iter_messages()]
    assert topics.count(TOPIC_TICK) == topics.count("/log") == topics.count("/iauv/check") == 60


def _disk_holding(monkeypatch, free_bytes):
    """A file system with ``free_bytes`` free for the log (the kernel's ENOSPC, raised where a write or a
    reservation would go past it)."""
    reserve, writev = os.posix_fallocate, appendfile._writev

    def fallocate(fd, offset, length):
        if offset + length > free_bytes:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        reserve(fd, offset, length)

    def limited_writev(fd, parts):
        if os.lseek(fd, 0, os.SEEK_CUR) + sum(map(len, parts)) > free_bytes:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return writev(fd, parts)

    monkeypatch.setattr(os, "posix_fallocate", fallocate)
    monkeypatch.setattr(appendfile, "_writev", limited_writev)


def test_a_log_that_cannot_reserve_its_next_window_goes_on_with_writes_and_is_the_same_file(tmp_path,
                                                                                             monkeypatch):
    """Less free space than a window (but enough for the log): the rest is written, not mapped; same bytes."""
    reference = assemble(RunSpec(DOCK, seed=1, perception="model", log_path=tmp_path / "ref.mcap"))
    reference.run()
    size = (tmp_path / "ref.mcap").stat().st_size
    monkeypatch.setattr(appendfile, "WINDOW_BYTES", 64 * mmap.ALLOCATIONGRANULARITY)
    _disk_holding(monkeypatch, size + 100)
    run = assemble(RunSpec(DOCK, seed=1, perception="model", log_path=tmp_path / "tight.mcap"))
    assert run.recorder.sink._out.mapped
    run.run()
    assert run.recorder.sink._out._writes is not None            # it did run out of windows
    ours, theirs = read_log(tmp_path / "tight.mcap"), read_log(tmp_path / "ref.mcap")
    assert ours.complete and ours.ticks[:-1] == theirs.ticks[:-1]


def test_a_full_disk_stops_the_run_with_one_line_and_leaves_the_log_readable_up_to_there(tmp_path,
                                                                                         monkeypatch, capsys):
    from iauv.tools.cli import main

    monkeypatch.setattr(appendfile, "WINDOW_BYTES", 16 * mmap.ALLOCATIONGRANULARITY)
    _disk_holding(monkeypatch, 200_000)
    path = tmp_path / "full.mcap"
    code = main(["run", str(DOCK), "--perception", "model", "--seed", "1", "--log", str(path), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and err[0].startswith("iauv: cannot write the log") and "No space left" in err[0]
    log = read_log(path)
    assert not log.complete and 10 < len(log.ticks) < 300
    assert path.stat().st_size <= 200_000


def test_a_log_path_that_cannot_be_written_is_one_line_and_exit_2(tmp_path, capsys):
    from iauv.tools.cli import main

    code = main(["run", str(DOCK), "--perception", "model", "--log", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("--log: cannot write")


def test_a_log_left_unclosed_ends_in_zeros_and_reads_up_to_its_last_segment(tmp_path):
    """What a killed run leaves: the rest of the mapping's last window is zero bytes; the reader stops
    before them (the SIGKILL itself is tests/test_replay.py's)."""
    path = tmp_path / "left.mcap"
    run = assemble(RunSpec(DOCK, seed=1, perception="model", log_path=path, timeout_s=3.0))
    assert run.recorder.sink._out.mapped
    result = run.runner.run()           # the runner alone: the recorder never closes the log
    data = path.read_bytes()
    assert len(data) % appendfile.WINDOW_BYTES == 0 and data.endswith(b"\0" * 1000)
    log = read_log(path)
    assert not log.complete and [t["tick"] for t in log.ticks] == list(range(1, run.runner.ticks + 1))
    run.recorder.close(result)
    closed = path.read_bytes()
    assert closed.startswith(data.rstrip(b"\0")) and not closed.endswith(b"\0")
    assert read_log(path).complete


def test_the_log_is_readable_after_every_tick_while_the_run_goes_on(tmp_path):
    path = tmp_path / "live.mcap"
    run = assemble(RunSpec(DOCK, seed=1, perception="model", log_path=path, timeout_s=4.0))
    seen = []

    def peek(info):
        if info.tick % 10 == 0:
            log = read_log(path)
            seen.append((info.tick, len(log.ticks), log.complete))

    run.runner.add_observer(peek)   # after the recorder: the tick is written when peek reads
    run.run()
    assert seen and all(n == tick and not complete for tick, n, complete in seen)


def test_blackboard_writes_and_failures_are_recorded_when_they_happen(tmp_path):
    path = tmp_path / "bb.yaml"
    path.write_text(BLACKBOARD, encoding="utf-8")
    run = assemble(RunSpec(parse_mission(BLACKBOARD, path), perception="model", keep_trace=True))
    run.run()
    writes = [(m["tick"], m["blackboard"]) for m in run.trace.ticks if m["blackboard"]]
    assert writes == [(1, {"plan/step": 1}), (4, {"plan/step": 2})]
    timeout = assemble(RunSpec(DOCK, seed=1, perception="model", keep_trace=True, timeout_s=2.0))
    timeout.run()
    failures = [(m["kind"], f["reason"]) for m in timeout.trace.ticks for f in m["failures"]]
    assert failures == [("end", "MISSION_TIMEOUT")]


def test_encodings_round_trip_exactly_through_json():
    rng = np.random.default_rng(7)
    nav = NavigationEstimate(t_s=1.1, position_m=rng.normal(size=3), rpy_rad=rng.normal(size=3),
                             velocity_mps=rng.normal(size=3), angular_velocity_radps=rng.normal(size=3),
                             position_covariance=rng.normal(size=(3, 3)),
                             velocity_covariance=np.eye(3) * 1e-7,
                             landmark=LandmarkEstimate(rng.normal(size=3), rng.normal(size=3),
                                                       rng.normal(size=(6, 6)), rng.normal(size=(3, 3))))
    back = decode_navigation(json.loads(json.dumps(encode_navigation(nav))))
    for name in ("position_m", "rpy_rad", "velocity_mps", "position_covariance", "velocity_covariance"):
        assert np.array_equal(getattr(back, name), getattr(nav, name))
    assert np.array_equal(back.landmark.covariance, nav.landmark.covariance)
    det = Detection(DetectionKind.PANEL, 2.5, "front", rng.normal(size=(4, 4)), None, 0.8, {"inliers": 41})
    det_back = decode_detection(json.loads(json.dumps(encode_detection(det))))
    assert np.array_equal(det_back.T_camera_object, det.T_camera_object)
    assert (det_back.kind, det_back.covariance, det_back.extras) == (det.kind, None, {"inliers": 41})
    arm = ArmState(3.0, rng.normal(size=4), rng.normal(size=4), True, False, (False, True, False, False))
    arm_back = decode_arm(json.loads(json.dumps(encode_arm(arm))))
    assert np.array_equal(arm_back.joint_positions_rad, arm.joint_positions_rad)
    assert arm_back.at_limits == arm.at_limits
    req = MotionRequest(RequestKind.POSE, (0.1, 0.2, 1 / 3, 0.0, 0.0, -2.0),
                        (False, False, False, True, True, False), "home", Priority.SAFETY, 4.2, 0.3)
    assert decode_request(json.loads(json.dumps(encode_request(req)))) == req


def test_the_fast_json_encoding_reads_back_as_the_standard_one_nan_and_all():
    from iauv.tools.recorder import _json

    nav = NavigationEstimate(t_s=float("nan"), position_m=np.array([np.nan, np.inf, -np.inf]),
                             rpy_rad=np.zeros(3), velocity_mps=np.array([1e-300, -0.0, 1 / 3]),
                             angular_velocity_radps=np.zeros(3), position_covariance=np.eye(3),
                             velocity_covariance=None, landmark=None)
    values = [encode_navigation(nav), {"big": 2 ** 80, 3: "int key", "t": (1.5, None)}, [None, 0.1, "NaN"],
              {"x": np.float64(2.5), "a": np.arange(3), "s": {1}}, float("inf"), None, 5e-324]
    for value in values:
        expected = json.dumps(value, default=lambda v: v.tolist() if hasattr(v, "tolist") else list(v))
        got = json.loads(_json(value))
        assert json.dumps(got) == json.dumps(json.loads(expected)), value
    back = decode_navigation(json.loads(_json(encode_navigation(nav))))
    assert np.isnan(back.t_s) and np.isnan(back.position_m[0])
    assert list(back.position_m[1:]) == [np.inf, -np.inf]
    assert str(back.velocity_mps[1]) == "-0.0" and back.velocity_mps[2] == 1 / 3


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_ends_the_run_cleanly_with_the_log_closed_and_the_vehicle_safe(tmp_path, signum):
    path = tmp_path / "term.mcap"
    proc = start_slow_run(path)
    try:
        wait_for_tick(proc, 30)
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "status INTERRUPTED" in out
    log = read_log(path)
    assert log.complete
    trace = log.trace
    assert trace.status == "INTERRUPTED"
    assert trace.last_failure["reason"] == "INTERRUPTED"
    assert trace.last_failure["message"] == f"stopped by {signal.Signals(signum).name}"
    assert trace.safe_at_end
    assert trace.statuses("Docking mission")[-1] == "HALTED"
    # The interrupted run replays identically, stopping at the same tick.
    result = replay(log)
    assert result.identical, str(result.divergence)
    assert result.status == "INTERRUPTED"


@pytest.mark.parametrize("bad", ["not an mcap file", ""])
def test_reading_something_that_is_not_a_log_is_a_located_input_error(tmp_path, bad):
    from iauv.errors import InputError

    path = tmp_path / "bad.mcap"
    path.write_text(bad, encoding="utf-8")
    with pytest.raises(InputError, match=str(path)):
        read_log(path)


def test_a_logged_run_with_a_scenario_records_its_faults_and_reports_like_the_log(tmp_path, capsys):
    from iauv.tools.cli import main

    log, summary = tmp_path / "cmd.mcap", tmp_path / "summary.json"
    scenario = ROOT / "tests" / "data" / "logs" / "homing_blackout.yaml"
    code = main(["run", str(DOCK), "--log", str(log), "--seed", "1", "--scenario", str(scenario), "--quiet",
                 "--json", str(summary), "--timeout-s", "40", "--perception", "model"])
    assert code == 1                                  # the homing blackout and the timeout: a failure
    data = json.loads(summary.read_text(encoding="utf-8"))
    trace = read_log(log).trace
    assert trace.status == data["status"] == "FAILURE"
    assert trace.failure_reasons == [f["reason"] for f in data["failures"]]
    assert trace.metadata["scenario_name"] == "homing_blackout"
    assert trace.metadata["scenario_text"] == scenario.read_text(encoding="utf-8")
    # The scenario's node-triggered blackout was fired by the run.
    (_, fault), = trace.faults
    assert fault["kind"] == "camera_blackout" and fault["when"]["node_started"] == "Homing"


def test_iauv_run_with_log_records_a_log_that_iauv_replay_verifies(tmp_path, capsys):
    from iauv.tools import cli

    path = tmp_path / "cli.mcap"
    args = ["run", str(DOCK), "--seed", "2", "--perception", "model", "--quiet", "--log", str(path)]
    assert cli.main(args) == 0
    log = read_log(path)
    assert log.complete and log.trace.status == "SUCCESS"
    assert log.metadata["options"] == {"perception": "model"} and log.metadata["seed"] == 2
    assert cli.main(["replay", str(path), "--verify"]) == 0
    assert "verify: identical" in capsys.readouterr().out
    assert cli.main(["run", str(DOCK), "--quiet", "--log", str(tmp_path / "none" / "x.mcap")]) == 2
    assert "--log: no such directory" in capsys.readouterr().err
