"""Logs are untrusted input: their integrity, their records' shapes, and where their stored files may go.

A log handed to ``iauv replay``, ``--timeline`` or ``iauv plot`` may be cut short by a killed run (normal:
it is read up to its last complete segment), corrupted (a bad disk, a bad copy), or crafted. This module
tells the three apart and keeps a crafted log from reaching outside the replay's own folder:

- **Integrity** (:func:`check_integrity`). A finished log ends with MCAP's footer; its summary CRC covers
  the summary, and the data-end record's CRC covers every byte before it (the recorder computes both;
  MCAP's "0 = not computed" is accepted for logs written before that). Every record is then read, and
  the summary's message count must equal the messages found. Any mismatch is corruption, wherever it is.
  A log without a footer is a cut-short run: it is read up to where the file ends (before the zero bytes
  a killed run leaves after its last record, :func:`content_size`), and anything wrong
  *before* the last record (a bad opcode, an undecodable record, a CRC) is corruption too. A corrupted
  length field in the last records of a cut-short log cannot be told from the cut itself: that is the one
  case read as "cut short".
- **Checkpoints**: after every segment the recorder writes the CRC-32 of every byte before it
  (``/iauv/check``), so a cut-short log is verified up to its last complete segment too; only the segment
  in progress when the run was killed is unverified.
- **Shapes** (:func:`check_tree`, :func:`check_tick`, :func:`check_inputs`): every message is checked for
  the keys and types the readers use before anything uses it.
- **Stored files** (:func:`write_stored_files`): a log stores the mission's texts keyed by their path
  relative to the mission's folder. A key is used only if it is a plain relative path (no ``..``, not
  absolute, no NUL or control characters, at most :data:`iauv.limits.MAX_INCLUDES` of them, each text at
  most :data:`iauv.limits.MAX_FILE_BYTES`), and the resolved target must lie under the folder.

Every problem is an :class:`iauv.errors.InputError` naming the log, so the commands print one line and
exit 2.
"""

from __future__ import annotations

import contextlib
import math
import mmap
import os
import re
import struct
import zlib
from collections.abc import Iterator, Mapping
from pathlib import Path, PurePosixPath
from typing import Any

from iauv import limits
from iauv.errors import InputError
from iauv.tools.log_schemas import STATUSES
from iauv.yamlsrc import BIDI_OVERRIDES

MAGIC = b"\x89MCAP0\r\n"
_FOOTER_OPCODE = 0x02
_DATA_END_OPCODE = 0x0F
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4         # opcode, record length, summary_start, summary_offset_start, crc
_DATA_END_LEN = 1 + 8 + 4
_BAD_PATH_CHARS = re.compile(r"[\x00-\x1f\x7f\\]")


class LogCorrupted(InputError):
    """A log whose bytes do not match its own checksums or structure."""


def corrupt(path: str | Path, what: str) -> LogCorrupted:
    return LogCorrupted(f"corrupted log: {what}", file=str(path))


def _crc_of(stream: Any, start: int, end: int, crc: int = 0) -> int:
    stream.seek(start)
    remaining = end - start
    while remaining > 0:
        block = stream.read(min(remaining, 1 << 20))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        remaining -= len(block)
    return crc


def content_size(stream: Any, size: int) -> int:
    """The size of a log without the zero bytes that a killed run leaves after its last record (the
    unwritten rest of the recorder's last window of the file, :mod:`iauv.tools.appendfile`): the offset
    after its last non-zero byte. A record cut there is the cut of a killed run, read as such; a segment
    itself always ends in its checkpoint's JSON text."""
    if size == 0:
        return 0
    stream.seek(size - 1)
    if stream.read(1) != b"\0":
        return size                             # the usual case: a finished log, or a writes-only one
    end = size
    while end > 0:
        start = max(0, end - (1 << 20))
        stream.seek(start)
        stripped = stream.read(end - start).rstrip(b"\0")
        if stripped:
            return start + len(stripped)
        end = start
    return 0


class Prefix:
    """A binary file read as if it ended after ``size`` bytes (a log without its zero tail)."""

    def __init__(self, stream: Any, size: int) -> None:
        self._stream = stream
        self._left = size - stream.tell()

    def read(self, n: int = -1) -> bytes:
        if n < 0 or n > self._left:
            n = max(self._left, 0)
        data = self._stream.read(n)
        self._left -= len(data)
        return data

    def tell(self) -> int:
        return self._stream.tell()


_CHECKPOINT_TEXT = re.compile(rb'\{"offset":([0-9]{1,20}),"crc":[0-9]{1,10}\}')


def goes_on_after(path: str | Path, start: int, size: int) -> bool:
    """Whether a checkpoint's text (the recorder's ``{"offset":N,"crc":M}``, :meth:`iauv.tools.recorder.
    McapSink.checkpoint`) lies after byte ``start`` of the file and names a record beginning after it: then
    the record at ``start``, which seemed to run past the end of a cut-short log, has a damaged length. A
    log really cut inside its last segment holds no later checkpoint (the one of the segment being written
    names its own start, at most ``start``)."""
    if start >= size:
        return False
    with open(path, "rb") as file, mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as data:
        for match in _CHECKPOINT_TEXT.finditer(data, start, size):
            if int(match.group(1)) > start:
                return True
    return False


def check_integrity(path: str | Path) -> tuple[bool, int]:
    """Check a log's magic, size, footer and CRCs; return whether it is finished (has a footer) or cut
    short, and its size without a zero tail (:func:`content_size`). Raise :class:`LogCorrupted` (or
    InputError for an unreadable file) otherwise."""
    path = Path(path)
    try:
        stream = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise InputError(f"cannot read log: {exc.strerror}", file=str(path)) from None
    with stream:
        size = os.fstat(stream.fileno()).st_size
        if size > limits.MAX_LOG_BYTES:
            raise InputError(f"the log is {size} bytes; logs are limited to {limits.MAX_LOG_BYTES}",
                             file=str(path))
        if stream.read(len(MAGIC)) != MAGIC:
            raise InputError("not an MCAP log (bad magic)", file=str(path))
        size = max(content_size(stream, size), len(MAGIC))
        if size < 2 * len(MAGIC) + _FOOTER_LEN:
            return False, size
        stream.seek(size - len(MAGIC))
        if stream.read(len(MAGIC)) != MAGIC:
            return False, size                 # no trailing magic: a run cut short
        stream.seek(size - len(MAGIC) - _FOOTER_LEN)
        footer = stream.read(_FOOTER_LEN)
        opcode, length, summary_start, summary_offset_start, summary_crc = struct.unpack("<BQQQI", footer)
        footer_at = size - len(MAGIC) - _FOOTER_LEN
        if opcode != _FOOTER_OPCODE or length != 20 or not len(MAGIC) <= summary_start <= footer_at \
                or not (summary_offset_start == 0 or summary_start <= summary_offset_start <= footer_at):
            raise corrupt(path, "the footer is malformed")
        if summary_crc != 0:
            crc = _crc_of(stream, summary_start, footer_at)
            crc = zlib.crc32(footer[:-4], crc)
            if crc != summary_crc:
                raise corrupt(path, "the summary does not match its CRC")
        data_end_at = summary_start - _DATA_END_LEN
        if data_end_at < len(MAGIC):
            raise corrupt(path, "no data end record")
        stream.seek(data_end_at)
        opcode, length, data_crc = struct.unpack("<BQI", stream.read(_DATA_END_LEN))
        if opcode != _DATA_END_OPCODE or length != 4:
            raise corrupt(path, "the data end record is malformed")
        if data_crc != 0 and _crc_of(stream, 0, data_end_at) != data_crc:
            raise corrupt(path, "the data section does not match its CRC")
    return True, size


def check_checkpoints(path: str | Path, checkpoints: list[Any]) -> None:
    """Check the recorder's checkpoints (``/iauv/check``: the CRC-32 of every byte before each one, in
    file order) against the file, so that a log cut short is verified up to its last segment."""
    crc, done = 0, 0
    with open(path, "rb") as stream:
        for point in checkpoints:
            offset = point.get("offset") if isinstance(point, dict) else None
            if not _is_int(offset) or not done <= offset or not _is_int(point.get("crc")):
                raise corrupt(path, "a malformed checkpoint")
            crc = _crc_of(stream, done, offset, crc)
            done = offset
            if crc != point["crc"]:
                raise corrupt(path, f"the bytes before offset {offset} do not match their CRC")


# ---------------------------------------------------------------------------------------------------------
# Record shapes


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_num(value: Any) -> bool:
    return (_is_int(value) or isinstance(value, float)) and math.isfinite(value)


# Control characters, and the bidirectional overrides that make a text print in another order than it is
# stored (refused in YAML files too).
_CONTROL = re.compile(f"[\x00-\x08\x0b-\x1f\x7f-\x9f{BIDI_OVERRIDES}]")


def _text_ok(value: Any, depth: int = 0) -> bool:
    """No control characters (a crafted log must not drive the terminal that prints its timeline)."""
    if isinstance(value, str):
        return not _CONTROL.search(value)
    if depth > 20:
        return False
    if isinstance(value, dict):
        return all(_text_ok(k, depth + 1) and _text_ok(v, depth + 1) for k, v in value.items())
    if isinstance(value, list):
        return all(_text_ok(v, depth + 1) for v in value)
    return True


def check_tree(nodes: Any, path: str | Path) -> list[dict[str, Any]]:
    """The ``/iauv/tree`` message's nodes: pre-order, each with its index, names and parent."""
    if not isinstance(nodes, list) or not nodes:
        raise corrupt(path, "the tree message holds no node list")
    for i, node in enumerate(nodes):
        if not isinstance(node, dict) or node.get("index") != i or not _is_int(node.get("index")):
            raise corrupt(path, f"tree node {i} is malformed")
        parent = node.get("parent")
        if not (parent is None and i == 0 or _is_int(parent) and 0 <= parent < i):
            raise corrupt(path, f"tree node {i} has a bad parent")
        for key in ("name", "path", "class"):
            if not isinstance(node.get(key), str):
                raise corrupt(path, f"tree node {i}: '{key}' is not text")
        for key in ("phase", "source"):
            if node.get(key) is not None and not isinstance(node.get(key), str):
                raise corrupt(path, f"tree node {i}: '{key}' is not text")
        if not _text_ok(node):
            raise corrupt(path, f"tree node {i}: control characters in its text")
    return nodes


def check_tick(message: Any, n_nodes: int, path: str | Path) -> dict[str, Any]:
    """One ``/iauv/tick`` message: a segment (tick or end) with statuses, failures, outputs, faults."""
    if not isinstance(message, dict):
        raise corrupt(path, "a tick message is not a mapping")
    where = f"segment {message.get('segment')!r}"
    if not _is_int(message.get("segment")) or not isinstance(message.get("kind"), str):
        raise corrupt(path, f"{where}: no segment number or kind")
    if message.get("tick") is not None and not _is_int(message.get("tick")):
        raise corrupt(path, f"{where}: the tick is not a number")
    if not _is_num(message.get("t_s")):
        raise corrupt(path, f"{where}: the time is not a finite number")
    status = message.get("status", [])
    if not isinstance(status, list) or not all(
            isinstance(s, list) and len(s) == 2 and _is_int(s[0]) and 0 <= s[0] < n_nodes
            and s[1] in STATUSES for s in status):
        raise corrupt(path, f"{where}: malformed node statuses")
    for key in ("failures", "outputs", "faults"):
        value = message.get(key, [])
        if not isinstance(value, list):
            raise corrupt(path, f"{where}: '{key}' is not a list")
    for failure in message.get("failures", []):
        if not isinstance(failure, dict):
            raise corrupt(path, f"{where}: a failure is not a mapping")
    for output in message.get("outputs", []):
        if not (isinstance(output, list) and len(output) == 2 and isinstance(output[0], str)):
            raise corrupt(path, f"{where}: a malformed output")
    for fault in message.get("faults", []):
        if not isinstance(fault, dict):
            raise corrupt(path, f"{where}: a fault is not a mapping")
    if message.get("phase") is not None and not isinstance(message.get("phase"), str):
        raise corrupt(path, f"{where}: the phase is not text")
    if not isinstance(message.get("blackboard", {}), dict):
        raise corrupt(path, f"{where}: the blackboard is not a mapping")
    if "result" in message and not isinstance(message["result"], dict):
        raise corrupt(path, f"{where}: the result is not a mapping")
    if not all(_text_ok(message.get(k)) for k in ("kind", "phase", "failures", "outputs", "faults",
                                                   "blackboard", "result")):
        raise corrupt(path, f"{where}: control characters, or nesting deeper than 20, in its text")
    return message


#: The metadata's names, printed by the tools (headers, figure titles): text of at most this many characters.
_METADATA_NAMES = ("mission_name", "mission_file", "scenario_name", "scenario_file")
MAX_NAME_CHARS = 1024


def check_metadata(metadata: Any, path: str | Path) -> dict[str, Any]:
    """The ``iauv`` metadata record's names: text (or none) of at most :data:`MAX_NAME_CHARS` characters,
    without control characters (the rest is checked where it is used: the mission texts when they are
    written out, the generator's state when it is rebuilt)."""
    if not isinstance(metadata, dict):
        raise corrupt(path, "the metadata is malformed")
    for key in _METADATA_NAMES:
        value = metadata.get(key)
        if value is None:
            continue
        if (not isinstance(value, str) or len(value) > MAX_NAME_CHARS or not _text_ok(value)
                or "\n" in value or "\t" in value):
            raise corrupt(path, f"the metadata's {key} is not a name of at most {MAX_NAME_CHARS} characters "
                                f"without control characters")
    return metadata


def check_inputs(reads: Any, path: str | Path) -> dict[str, Any]:
    """One segment's recorded reads: key -> list of [index, value]."""
    if not isinstance(reads, dict) or not all(
            isinstance(k, str) and isinstance(v, list)
            and all(isinstance(item, list) and len(item) == 2 and _is_int(item[0]) for item in v)
            for k, v in reads.items()):
        raise corrupt(path, "malformed recorded inputs")
    return reads


@contextlib.contextmanager
def log_content(path: str | Path, what: str = "log") -> Iterator[None]:
    """Turn a failure to decode a recorded value (a value of the wrong type or shape that passed the
    record checks above, e.g. a navigation estimate missing a field) into one located line."""
    try:
        yield
    except (LookupError, TypeError, ValueError, AttributeError, ArithmeticError, RecursionError) as exc:
        if isinstance(exc, InputError):
            raise
        detail = type(exc).__name__
        raise corrupt(path, f"a recorded value cannot be decoded ({detail} in the {what})") from None


# ---------------------------------------------------------------------------------------------------------
# Stored files


def stored_name(name: Any, log: str | Path) -> PurePosixPath:
    """A stored file's key, if it is a plain relative path; else a :class:`LogCorrupted` error."""
    if not isinstance(name, str) or not name or len(name) > 1024 or _BAD_PATH_CHARS.search(name):
        raise corrupt(log, f"stored file name {str(name)[:80]!r} is not a plain relative path")
    rel = PurePosixPath(name)
    if rel.is_absolute() or any(part in ("..", "") for part in rel.parts) or name.startswith("~"):
        raise corrupt(log, f"stored file name {name[:80]!r} leaves the replay's folder")
    return rel


def write_stored_files(folder: str | Path, texts: Any, log: str | Path) -> None:
    """Write a log's stored mission texts under ``folder``, each confined to it (see the module doc)."""
    if not isinstance(texts, Mapping) or len(texts) > limits.MAX_INCLUDES:
        raise corrupt(log, "the stored mission texts are malformed")
    root = Path(folder).resolve()
    for name, text in texts.items():
        rel = stored_name(name, log)
        if not isinstance(text, str) or len(text) > limits.MAX_FILE_BYTES:
            raise corrupt(log, f"stored file {name[:80]!r} is not a text within the size limit")
        target = root.joinpath(*rel.parts)
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:      # a stored file where a folder must be, a name too long...
            raise corrupt(log, f"stored file {name[:80]!r} cannot be written ({exc.strerror})") from None
        if not target.parent.resolve().is_relative_to(root):
            raise corrupt(log, f"stored file name {name[:80]!r} leaves the replay's folder")
        flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0)
        try:
            fd = os.open(target, flags, 0o600)
        except OSError as exc:
            raise corrupt(log, f"stored file {name[:80]!r} cannot be written ({exc.strerror})") from None
        with os.fdopen(fd, "w", encoding="utf-8", errors="strict") as out:
            try:
                out.write(text)
            except UnicodeEncodeError:
                raise corrupt(log, f"stored file {name[:80]!r} is not valid text") from None
