"""Logs are untrusted input (tools/logcheck.py): a crafted log writes nothing outside the replay's folder,
corruption anywhere but at the very end is reported as corruption, and replay, timeline and plot answer
every bad log with one line and exit 2."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path

import pytest
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from iauv.executive.loader import load_mission
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.cli import main
from iauv.tools.recorder import read_log

ROOT = Path(__file__).resolve().parents[1]
CHECKED_IN = ROOT / "tests" / "data" / "logs" / "dock_homing_blackout.mcap"


def rewrite(source: Path, target: Path, *, metadata=None, message=None) -> Path:
    """Copy a log through the MCAP library's writer (with its CRCs), editing the metadata or messages:
    what a crafted log looks like (valid MCAP, valid checksums, hostile content)."""
    with open(source, "rb") as src, open(target, "wb") as out:
        writer = Writer(out, compression=CompressionType.NONE, use_chunking=False, enable_data_crcs=True)
        writer.start(profile="", library="iauv")
        schemas, topics = {}, {}
        for record in StreamReader(src).records:
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel) and record.id not in topics:
                topics[record.id] = (writer.register_channel(record.topic, record.message_encoding,
                                                             schemas[record.schema_id]), record.topic,
                                     record.message_encoding)
            elif isinstance(record, Metadata):
                data = dict(record.metadata)
                if metadata is not None:
                    metadata(data)
                writer.add_metadata(record.name, data)
            elif isinstance(record, Message):
                channel, topic, encoding = topics[record.channel_id]
                if topic == "/iauv/check":      # the recorder's checkpoints: CRCs of the source's bytes
                    continue
                data = record.data
                if message is not None and encoding == "json":
                    data = message(topic, json.loads(data))
                    data = json.dumps(data).encode()
                writer.add_message(channel, record.log_time, data, record.publish_time, record.sequence)
        writer.finish()
    return target


def at_segment(segment: int, edit):
    """A ``rewrite`` message editor: ``edit`` applied to the tick message of ``segment`` only."""
    def craft(topic, message):
        if topic == "/iauv/tick" and message.get("segment") == segment:
            return edit(message)
        return message
    return craft


def run_cli(args, capsys) -> tuple[int, str]:
    code = main(args)
    err = capsys.readouterr().err.strip()
    return code, err


@pytest.mark.parametrize("name", ["../../escaped.yaml", "/tmp/iauv-escaped-abs.yaml", "a/../../escaped.yaml",
                                  "~/escaped.yaml", "a\x00b.yaml", "lib\\..\\..\\escaped.yaml", ""])
def test_a_stored_file_name_leaving_the_folder_is_refused_and_nothing_is_written(name, tmp_path, capsys):
    def craft(data):
        texts = json.loads(data["mission_texts"])
        texts[name] = "mission: evil\ntree: {succeed: }\n"
        data["mission_texts"] = json.dumps(texts)

    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    log = rewrite(CHECKED_IN, work / "crafted.mcap", metadata=craft)
    before = set(tmp_path.rglob("*"))
    code, err = run_cli(["replay", "--verify", str(log)], capsys)
    assert code == 2
    assert err.startswith(f"{log}: corrupted log: stored file name") and "\n" not in err
    assert set(tmp_path.rglob("*")) == before
    assert not Path("/tmp/iauv-escaped-abs.yaml").exists()


def test_a_crafted_mission_file_name_is_confined_too(tmp_path, capsys):
    def craft(data):
        data["mission_file"] = json.dumps("../../../etc/passwd")

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", metadata=craft)
    code, err = run_cli(["replay", "--verify", str(log)], capsys)
    assert code == 2 and "\n" not in err


def test_the_rewritten_log_itself_still_verifies(tmp_path, capsys):
    log = rewrite(CHECKED_IN, tmp_path / "copy.mcap")
    code = main(["replay", "--verify", str(log)])
    assert code == 0
    assert "verify: identical" in capsys.readouterr().out


@pytest.mark.parametrize("command", [["replay", "--verify"], ["replay", "--timeline"], ["plot", "--out"]])
def test_bit_flips_anywhere_in_a_finished_log_are_reported_as_corruption(command, tmp_path, capsys):
    data = rewrite(CHECKED_IN, tmp_path / "copy.mcap").read_bytes()
    rng = random.Random(13)
    for trial in range(12):
        flipped = bytearray(data)
        position = rng.randrange(len(data))
        flipped[position] ^= 1 << rng.randrange(8)
        path = tmp_path / f"flip{trial}.mcap"
        path.write_bytes(bytes(flipped))
        args = [*command, str(tmp_path / "plots")] if command[0] == "plot" else list(command)
        args.append(str(path))
        code, err = run_cli(args, capsys)
        assert code == 2, (position, err)
        assert err.startswith(str(path)) and "\n" not in err


def recorded(tmp_path) -> Path:
    """A short run recorded by the recorder itself (with its checkpoints)."""
    path = tmp_path / "run.mcap"
    mission = load_mission(ROOT / "missions" / "dock.yaml")
    assemble(RunSpec(mission, seed=2, perception="model", log_path=path, timeout_s=6.0)).run()
    return path


def test_corruption_in_the_middle_of_a_cut_short_log_is_corruption_but_the_cut_is_not(tmp_path, capsys):
    data = recorded(tmp_path).read_bytes()
    cut = data[: len(data) * 3 // 4]
    (tmp_path / "cut.mcap").write_bytes(cut)
    log = read_log(tmp_path / "cut.mcap")
    assert not log.complete and log.ticks
    # A digit changed inside a tick message in the first half: valid JSON, valid MCAP, but not what was
    # written; the recorder's checkpoints give it away.
    middle = cut.index(b'"t_s":', len(cut) // 3) + 6
    while not chr(cut[middle]).isdigit():
        middle += 1
    changed = bytearray(cut)
    changed[middle] = ord("7") if changed[middle] != ord("7") else ord("8")
    (tmp_path / "changed.mcap").write_bytes(bytes(changed))
    code, err = run_cli(["replay", "--timeline", str(tmp_path / "changed.mcap")], capsys)
    assert code == 2 and "corrupted log" in err


@pytest.mark.parametrize("edit", [
    lambda m: {**m, "status": [[10_000, "RUNNING"]]},
    lambda m: {**m, "status": "RUNNING"},
    lambda m: {**m, "t_s": "soon"},
    lambda m: {**m, "outputs": [["motion.request", {"kind": "pose"}]]},
    lambda m: {**m, "reads": {"nav": [[0, {"t_s": "x"}]]}},
    lambda m: {**m, "reads": {"nav": "nothing"}},
    lambda m: [],
])
def test_malformed_records_in_a_valid_file_give_one_line_and_exit_2(edit, tmp_path, capsys):
    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", message=at_segment(5, edit))
    code, err = run_cli(["replay", "--verify", str(log)], capsys)
    assert code in (1, 2) and err.count("\n") == 0, err      # refused, or a divergence reported
    # The timeline and the plot may not read the edited value at all; when they do, one line and exit 2.
    for command in (["replay", "--timeline", str(log)], ["plot", "--out", str(tmp_path / "plots"), str(log)]):
        code, err = run_cli(command, capsys)
        assert code in (0, 2) and err.count("\n") == 0, (command, err)
        assert (code == 2) == bool(err), (command, err)


@pytest.mark.parametrize("text", ["\x1b[2J\x1b[31mowned", "\ud800", "dock\u202ekcatta"])
def test_control_characters_and_surrogates_in_recorded_text_are_refused(text, tmp_path, capsys):
    def craft(topic, message):
        if topic == "/iauv/tree":
            message["nodes"][0]["name"] = text
        return message

    def dump(topic, message):
        return craft(topic, message)

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", message=dump)
    code, err = run_cli(["replay", "--timeline", str(log)], capsys)
    assert code == 2 and "corrupted log" in err and "\x1b" not in err


@pytest.mark.parametrize("runner", [{"tick_rate_hz": 0}, {"tick_rate_hz": "fast"}, {"config": {"x": 1}},
                                    "nothing"])
def test_crafted_runner_settings_in_the_metadata_give_one_line(runner, tmp_path, capsys):
    def craft(data):
        data["runner"] = json.dumps(runner)

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", metadata=craft)
    code, err = run_cli(["replay", "--verify", str(log)], capsys)
    assert code in (0, 1, 2) and err.count("\n") == 0, err     # never an exception out of main


@pytest.mark.parametrize("name", ["test", "__init__", "default_rng", "bit_generator", 7])
def test_the_generator_a_log_names_is_one_of_numpys_bit_generators_and_nothing_else(name, tmp_path, capsys,
                                                                                     monkeypatch):
    # np.random.test() would run numpy's test suite (writing a .pytest_cache where it runs).
    def craft(data):
        state = json.loads(data["rng_state"])
        state["bit_generator"] = name
        data["rng_state"] = json.dumps(state)

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", metadata=craft)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    code, err = run_cli(["replay", "--verify", str(log)], capsys)
    assert code == 2 and err.count("\n") == 0 and "corrupted log" in err, err
    assert list(work.iterdir()) == []


@pytest.mark.parametrize("names", [("lib2", "lib2/x.yaml"), ("lib2/x.yaml", "lib2"),
                                   ("a" * 300 + "/x.yaml",)])
def test_stored_file_names_that_cannot_be_written_together_are_one_line(names, tmp_path, capsys):
    def craft(data):
        texts = json.loads(data["mission_texts"])
        for name in names:
            texts[name] = "x: 1\n"
        data["mission_texts"] = json.dumps(texts)

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", metadata=craft)
    code, err = run_cli(["replay", "--verify", str(log)], capsys)
    assert code == 2 and err.count("\n") == 0 and "cannot be written" in err, err


def test_an_error_in_a_stored_mission_names_the_log_and_the_stored_file_not_a_temporary_one(tmp_path,
                                                                                             capsys):
    def craft(data):
        data["mission_parameters"] = json.dumps({"attempts": "many"})

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", metadata=craft)
    code, err = run_cli(["replay", "--verify", str(log)], capsys)
    assert code == 2 and err.startswith(f"{log}: the stored mission dock.yaml:"), err
    assert "iauv-replay-" not in err


@pytest.mark.parametrize("key, value", [("mission_name", "dock\x1b]0;x\x07"), ("scenario_name", "a\nb"),
                                        ("mission_name", "m" * 5000), ("mission_file", 3)])
def test_names_in_the_metadata_are_short_text_without_control_characters(key, value, tmp_path, capsys):
    def craft(data):
        data[key] = json.dumps(value)

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", metadata=craft)
    code, err = run_cli(["replay", "--timeline", str(log)], capsys)
    assert code == 2 and f"the metadata's {key}" in err and "\x1b" not in err, err


@pytest.mark.parametrize("edit", [
    lambda m: {**m, "status": [[0, "BOGUS"]]},
    lambda m: {**m, "outputs": [["motion.cancel", "\x1b]0;owned\x07"]]},
    lambda m: {**m, "outputs": [["motion.cancel", json.loads("[" * 900 + "]" * 900)]]},
])
def test_statuses_are_known_words_and_outputs_plain_text(edit, tmp_path, capsys):
    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", message=at_segment(5, edit))
    for command in (["replay", "--verify", str(log)], ["replay", "--timeline", str(log)]):
        code, err = run_cli(command, capsys)
        assert code == 2 and err.count("\n") == 0 and "segment 5" in err and "\x1b" not in err, err


def test_the_monitor_and_show_answer_a_badly_typed_recorded_value_with_one_line(tmp_path, capsys):
    def craft(topic, message):
        if topic == "/iauv/tick" and message.get("segment") == 5:
            nav = {**message["reads"]["nav"][0][1], "position_m": 5}
            return {**message, "reads": {**message["reads"], "nav": [[0, nav]]}}
        return message

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", message=craft)
    code, err = run_cli(["show", str(ROOT / "missions" / "dock.yaml"), "--log", str(log), "--at", "10"],
                        capsys)
    assert code == 2 and err.count("\n") == 0 and "in the monitor" in err, err


def test_a_message_beyond_the_size_limit_is_refused_before_it_is_parsed(tmp_path, capsys):
    from iauv import limits

    def craft(topic, message):
        if topic == "/iauv/truth" and message.get("segment") == 10:
            return {**message, "truth": [[]] * (limits.MAX_LOG_MESSAGE_BYTES // 4 + 1)}
        return message

    log = rewrite(CHECKED_IN, tmp_path / "crafted.mcap", message=craft)
    code, err = run_cli(["replay", "--timeline", str(log)], capsys)
    assert code == 2 and "a /iauv/truth message of" in err and err.count("\n") == 0, err


def test_a_damaged_length_in_the_middle_of_a_cut_short_log_is_corruption_not_a_shorter_log(tmp_path, capsys):
    # A length made larger runs past the end of a cut log: read as "the cut", it would silently end the log
    # there. The checkpoints after that record show the log went on.
    data = CHECKED_IN.read_bytes()
    cut = bytearray(data[: len(data) * 2 // 3])
    (tmp_path / "cut.mcap").write_bytes(cut)
    assert run_cli(["replay", "--verify", str(tmp_path / "cut.mcap")], capsys)[0] == 0
    starts = [int(m.group(1)) for m in re.finditer(rb'\{"offset":([0-9]+),"crc"', bytes(cut))]
    at = starts[len(starts) // 3]                   # a checkpoint record a third of the way in
    length = int.from_bytes(cut[at + 1:at + 9], "little")
    cut[at + 1:at + 9] = (length + (1 << 22)).to_bytes(8, "little")
    (tmp_path / "bad.mcap").write_bytes(cut)
    code, err = run_cli(["replay", "--verify", str(tmp_path / "bad.mcap")], capsys)
    assert code == 2 and f"the record at byte {at} runs past the end" in err, err
