"""Monte Carlo campaigns: many seeded runs of one mission, their statistics beside the paper's.

::

    iauv campaign MISSION --runs N [--workers K] [--scenario FILE ...] [--seed S]
                  [--perception images|model] [--timeout-s S] --out DIR [--scheduler ADDRESS] [--fresh]

Trial ``i`` (0-based) runs with seed ``S + i`` exactly as ``iauv run MISSION --seed S+i --scenario FILE``
would (the same vehicle factory and the same run generator ``default_rng([seed, 1])``), in a pool of
``K`` local processes (``spawn`` start method) or, with ``--scheduler``, on a Dask distributed cluster.
Given several ``--scenario`` files, trial ``i`` uses file ``i mod len(files)``: two files (still water and
the tank current) give the paper's "half of the dockings with the current".

``DIR`` receives:

- ``campaign.json``: what the campaign is (mission, scenarios, perception, first seed, timeout): the key
  that decides whether an existing ``DIR`` is resumed.
- ``runs.csv``: one row a run (:data:`COLUMNS`), appended and flushed as each run completes, in completion
  order; when the campaign ends it is rewritten sorted by seed, so the same first seed and the same number
  of runs give the same file whatever the worker count. The wall-clock columns (:data:`WALL_COLUMNS`) are
  the last ones and are the only ones that differ between two such campaigns.
- ``summary.json``: :func:`campaign_statistics` of the rows of ``runs.csv`` (exactly: the rows are read
  back from the file, floats written with ``repr``, before the statistics are computed), the seed range
  (``seeds: {first, last, count}``, both ends included), and the paper's numbers (``paper``) only when the
  mission docks (:func:`mission_docks`); a mission without docking has no paper column in the printed
  table and no docking plots.
- the campaign plots (:func:`iauv.tools.plots.campaign_figures`) when matplotlib is installed.

Resuming: when ``DIR`` already holds a ``campaign.json`` for the same mission file, scenario files,
perception, first seed and timeout, the campaign resumes by default: runs already in ``runs.csv`` are not
run again (a row cut short by a killed process is dropped and its seed re-run, :func:`read_rows`), and
``--runs`` may be larger than before to extend the campaign. ``runs.csv`` and ``campaign.json`` are read as
untrusted input (a damaged one is one line naming the file and line, exit 2, the folder left as it was), and
the campaign writes nowhere but in ``DIR``: a symbolic link there is replaced or refused, never written
through (the comment "The campaign's folder" in the code). A ``DIR`` holding a different campaign is an
error (exit 2) unless ``--fresh`` is given, which starts over. Ctrl-C or SIGTERM stops the campaign (exit
130): the finished rows stay in ``runs.csv``, the trials in flight are dropped. A ``campaign.lock`` file
lock keeps a second campaign out of a directory in use (exit 2).

Statistics (:func:`campaign_statistics`): success rate with its 95 % Wilson score interval; homing error
mean and sample standard deviation (``ddof=1``) in x, y, z (m, in the docking waypoint's frame) and yaw, over
the runs with a homing error; mean and 5/50/95th percentiles of the docking time (first docking, start of
the docking to seated, successful dockings only) and of the mission (simulated) time; failure reasons
counted three ways, in runs: every reason that occurred (``failure_reasons``), the final reason of each
failed run (``final_failure_reasons``) and, apart from those, the failures a run went on from
(``recovered_failure_reasons``: a retry, a selector or a ``force_success`` took them; every reason of a run
that succeeded, every reason but the last of one that failed); the success rate per
scenario and split by :func:`panel_in_view` of the true start pose (the ``start_*`` columns, in the panel
frame); the arm waypoint error, the mean distance of the estimated and of the true tool point to the
waypoints the arm reached (the run summary's ``arm_waypoints``, contacts left out), over all of them and
for the worst run. Percentiles are numpy's default linear interpolation. A mission with several dockings
(``missions/triton.yaml``) contributes the homing error and time of its first docking and the attempts of
all of them.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import os
import re
import shutil
import signal
import socket
import stat
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from iauv.errors import CommandLineError
from iauv.executive.loader import load_mission
from iauv.executive.model import REASON_PATTERN, Mission
from iauv.numbers import UNIT_BOUNDS, bound_for, first_out_of_range
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.lifeline import die_with_parent
from iauv.tools.plots import campaign_figures, plotting_available
from iauv.tools.start_pose import panel_in_view, start_in_panel
from iauv.vehicles.stub.scenario import Scenario, load_scenario
from iauv.yamlsrc import BIDI_OVERRIDES, read_text

# The paper's tank results (Palomeras et al., IROS 2014, sec. VIII; docs/parameters.md, "The paper's results
# used for comparison").
PAPER = {
    "dockings": 12,
    "successes": 11,
    "with_current": 6,
    "success_rate": 11 / 12,
    "sigma_x_m": 0.0207,
    "sigma_y_m": 0.0376,
    "sigma_z_m": 0.019,
    "sigma_yaw_deg": 0.76,
    "mean_docking_time_s": 115.0,
}

WALL_COLUMNS = ("wall_time_s",)
COLUMNS = (
    "seed", "scenario", "status", "sim_time_s", "dockings", "docking_attempts", "docking_time_s",
    "homing_x_m", "homing_y_m", "homing_z_m", "homing_yaw_rad", "failure_reasons",
    "start_x_m", "start_y_m", "start_z_m", "start_yaw_rad",
    "arm_waypoints", "arm_error_estimate_m", "arm_error_true_m", *WALL_COLUMNS,
)
_FLOAT_COLUMNS = ("sim_time_s", "docking_time_s", "homing_x_m", "homing_y_m", "homing_z_m", "homing_yaw_rad",
                  "start_x_m", "start_y_m", "start_z_m", "start_yaw_rad", "arm_error_estimate_m",
                  "arm_error_true_m", "wall_time_s")
_INT_COLUMNS = ("seed", "dockings", "docking_attempts", "arm_waypoints")
#: Durations, distances and counts: never negative.
_NON_NEGATIVE = ("sim_time_s", "docking_time_s", "arm_error_estimate_m", "arm_error_true_m", "wall_time_s",
                 "dockings", "docking_attempts", "arm_waypoints")
#: The largest magnitude of each numeric column (but the seed), by its unit as in a mission (core/numbers.py:
#: metres, seconds, radians; a count is held to the bound of any number).
_BOUNDS = {name: bound_for(name)[0] for name in (*_FLOAT_COLUMNS, *_INT_COLUMNS) if name != "seed"}
#: The statuses a campaign's run ends with: the runner's SUCCESS or FAILURE, or ERROR (the run raised,
#: :func:`run_trial`). A campaign never records an INTERRUPTED run: the trials a signal stops are dropped.
STATUSES = ("SUCCESS", "FAILURE", "ERROR")
#: A failure reason: the missions' reason pattern, or the EXCEPTION_<Name> of a run that raised.
_REASON = re.compile(f"{REASON_PATTERN.strip('^$')}|EXCEPTION_[A-Za-z_][A-Za-z0-9_]*")   # fullmatch
#: Characters no cell may hold: C0 and C1 controls (a line break, CR, ESC ... would cut or forge a record or
#: drive the terminal that prints the summary table), DEL, the Unicode line and paragraph separators, the
#: bidirectional embeddings, overrides and isolates (as in YAML text, core/yamlsrc.py) and surrogates.
_BAD_CHARS = re.compile(f"[\x00-\x1f\x7f-\x9f\u2028\u2029{BIDI_OVERRIDES}\ud800-\udfff]")
_WHOLE_NUMBER = re.compile(r"[0-9]{1,20}")
#: Bounds of a campaign's command-line values and of the runs.csv it reads back.
MAX_RUNS = 1_000_000
MAX_WORKERS = 256
MAX_RUNS_CSV_BYTES = 1 << 30
#: Rows of a runs.csv: a campaign has at most MAX_RUNS runs; the rest of this bound leaves room for rows
#: written twice.
MAX_RUNS_CSV_ROWS = 2 * MAX_RUNS
#: campaign.json holds the mission's and the scenarios' paths: 1 MiB is hundreds of 4 KiB paths.
MAX_CAMPAIGN_JSON_BYTES = 1 << 20
Z_95 = 1.959963984540054   # the 97.5th percentile of the standard normal


# ---------------------------------------------------------------------------------------------------------
# What a campaign is


@dataclass(frozen=True)
class CampaignSpec:
    """Everything that decides the runs of a campaign, except how many there are."""

    mission: str
    scenarios: tuple[str, ...] = ()
    perception: str = "model"
    first_seed: int = 0
    timeout_s: float | None = None

    def scenario_for(self, index: int) -> str | None:
        return self.scenarios[index % len(self.scenarios)] if self.scenarios else None

    def key(self) -> dict[str, Any]:
        return {"mission": str(Path(self.mission).resolve()),
                "scenarios": [str(Path(s).resolve()) for s in self.scenarios],
                "perception": self.perception, "first_seed": self.first_seed, "timeout_s": self.timeout_s}


@dataclass
class CampaignResult:
    out_dir: Path
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    ran: int                      # runs performed by this call (the others were already in runs.csv)
    interrupted: bool = False
    figures: list[Path] = field(default_factory=list)


# ---------------------------------------------------------------------------------------------------------
# One trial (runs in a worker process)


@lru_cache(maxsize=8)
def _mission(path: str) -> Mission:
    return load_mission(path)


@lru_cache(maxsize=8)
def _scenario(path: str) -> Scenario:
    return load_scenario(path)


def run_trial(mission: str, scenario: str | None, seed: int, perception: str = "model",
              timeout_s: float | None = None) -> dict[str, Any]:
    """One run, assembled exactly as ``iauv run`` assembles it (:func:`iauv.tools.assembly.assemble`:
    the scenario's node-triggered faults included); returns its ``runs.csv`` row. An exception inside the
    run is a row with status ``ERROR`` and the exception's type as failure reason, so one broken run does
    not end a campaign."""
    wall_start = time.perf_counter()
    scenario_name = ""
    try:
        loaded = _scenario(scenario) if scenario is not None else None
        scenario_name = getattr(loaded, "name", "") or ""
        run = assemble(RunSpec(_mission(mission), scenario=loaded, seed=seed, perception=perception,
                               timeout_s=timeout_s))
        start = start_in_panel(run.vehicle)
        result = run.run()
        row = row_from_summary(result.summary)
        row.update(start)
    except Exception as exc:  # noqa: BLE001 - recorded in the row, the campaign goes on
        row = {c: None for c in COLUMNS}
        # (a class name is an identifier, which may hold letters beyond ASCII: those are written as _ so
        # that the row reads back, read_rows)
        name = "".join(c if c.isascii() and (c.isalnum() or c == "_") else "_" for c in type(exc).__name__)
        row.update(seed=seed, status="ERROR", dockings=0, docking_attempts=0, arm_waypoints=0,
                   failure_reasons=f"EXCEPTION_{name}")
    row["seed"] = int(seed)
    row["scenario"] = scenario_name
    row["wall_time_s"] = time.perf_counter() - wall_start
    return row


def row_from_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The ``runs.csv`` row of a run's JSON summary (``executive/report.py``). Docking numbers are those of
    the first docking entry; ``docking_attempts`` counts the attempts of all of them."""
    dockings = list(summary.get("dockings") or [])
    first = dockings[0] if dockings else None
    docking_time = None
    homing: Mapping[str, Any] = {}
    if first is not None:
        if first.get("status") == "SUCCESS" and first.get("end_s") is not None:
            docking_time = float(first["end_s"]) - float(first["start_s"])
        homing = first.get("homing_error") or {}
    reasons = [str(f["reason"]) for f in summary.get("failures") or []]
    # Arm waypoints reached (those ended by a contact short of them, e.g. a stab in its seat, left out):
    # mean distance of the estimated and of the true tool point to the waypoint.
    waypoints = [w for w in summary.get("arm_waypoints") or [] if not w.get("contact")]
    estimate_m = [math.dist(w["estimated_base_m"], w["target_base_m"]) for w in waypoints]
    true_m = [float(w["true_error_m"]) for w in waypoints if w.get("true_error_m") is not None]
    return {
        "seed": summary.get("seed"),
        "scenario": "",
        "status": summary.get("status"),
        "sim_time_s": summary.get("sim_time_s"),
        "dockings": len(dockings),
        "docking_attempts": sum(int(d.get("attempts", 0)) for d in dockings),
        "docking_time_s": docking_time,
        "homing_x_m": homing.get("x_m"),
        "homing_y_m": homing.get("y_m"),
        "homing_z_m": homing.get("z_m"),
        "homing_yaw_rad": homing.get("yaw_rad"),
        "failure_reasons": ";".join(reasons),
        "start_x_m": None, "start_y_m": None, "start_z_m": None, "start_yaw_rad": None,
        "arm_waypoints": len(waypoints),
        "arm_error_estimate_m": float(np.mean(estimate_m)) if estimate_m else None,
        "arm_error_true_m": float(np.mean(true_m)) if true_m else None,
        "wall_time_s": summary.get("wall_time_s"),
    }


# ---------------------------------------------------------------------------------------------------------
# runs.csv


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def format_row(row: Mapping[str, Any]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([_cell(row.get(c)) for c in COLUMNS])
    return buffer.getvalue()


def _excerpt(text: str, size: int = 40) -> str:
    """``text`` quoted (control characters escaped), cut to ``size`` characters: an error line stays short."""
    return repr(text[:size]) + (f"... ({len(text)} characters)" if len(text) > size else "")


def _parse(name: str, text: str) -> Any:
    """The value of a cell of column ``name``; a ValueError naming the column when the column cannot hold
    it. Numbers are held to the bound of their unit, as the numbers of a mission are (core/numbers.py: a
    ``_m`` column to metres, ``_s`` to seconds, ``_rad`` to radians; a count to any number's bound)."""
    if name in _FLOAT_COLUMNS:
        if text == "":
            return None
        try:
            if len(text) > 40:      # (a float's repr has 24 characters at most)
                raise ValueError
            value: float | int = float(text)
        except ValueError:
            raise ValueError(f"'{name}' is not a number: {_excerpt(text)}") from None
        if not math.isfinite(value):
            raise ValueError(f"'{name}' is not a finite number: {_excerpt(text)}")
    elif name in _INT_COLUMNS:
        if text == "" and name != "seed":
            return None     # (an ERROR row written before its counts were zeros)
        if not _WHOLE_NUMBER.fullmatch(text):
            raise ValueError(f"'{name}' is not a whole number >= 0: {_excerpt(text)}")
        value = int(text)
        if name == "seed":
            if value >= 2**63:
                raise ValueError(f"'seed' = {value} is out of range: seeds are in [0, 2^63)")
            return value
    elif name == "status":
        if text not in STATUSES:
            raise ValueError(f"'status' is {_excerpt(text)}, not the status of a run ({', '.join(STATUSES)})")
        return text
    elif name == "failure_reasons":
        for reason in text.split(";") if text else ():
            if not _REASON.fullmatch(reason):
                raise ValueError(f"'failure_reasons' holds {_excerpt(reason)}, not a failure reason "
                                 "(capitals, digits and _, as a mission's reasons, or EXCEPTION_<Name>)")
        return text
    else:
        return text     # the scenario's name (its characters are checked with the whole line's)
    if abs(value) > _BOUNDS[name]:
        problem = first_out_of_range({name: value})
        raise ValueError(problem[1] if problem else f"'{name}' is out of range")
    if value < 0 and name in _NON_NEGATIVE:
        raise ValueError(f"'{name}' = {value!r} is negative (a duration, a distance or a count)")
    return value


def _records(text: str) -> Iterator[tuple[int, str, bool]]:
    """(line number, line without its end, whether it ended) of each line of ``text``. Only "\\n" ends a
    line (one "\\r" before it is part of the end): not the form feed, vertical tab, CR, U+2028 ... that
    ``str.splitlines`` also breaks at, so that no character inside a row can cut it in two."""
    start, number = 0, 1
    while start < len(text):
        end = text.find("\n", start)
        if end < 0:
            line = text[start:]
            yield number, line[:-1] if line.endswith("\r") else line, False
            return
        yield number, text[start:end - 1] if end > start and text[end - 1] == "\r" else text[start:end], True
        start, number = end + 1, number + 1


def _control_character(path: str | Path, number: int, line: str, header: bool = False) -> CommandLineError:
    found = _BAD_CHARS.search(line)
    assert found is not None
    char, at = found.group(), found.start()
    tail = " (a line ends at \\n or \\r\\n only)" if char == "\r" else ""
    if header:
        return CommandLineError(f"{path}:{number}: a control character {char!r} at character {at + 1} of the "
                                f"header{tail}")
    try:    # the cell it is in (the part of the line before it is clean)
        index = len(next(csv.reader([line[:at] + "x"]))) - 1
    except csv.Error:
        index = len(COLUMNS)
    where = f"in the '{COLUMNS[index]}' cell" if index < len(COLUMNS) else f"at character {at + 1}"
    return CommandLineError(f"{path}:{number}: a control character {char!r} {where}{tail}")


def _read_row(path: str | Path, number: int, line: str, ended: bool) -> dict[str, Any] | None:
    """The row of line ``number``; None for a last line cut short (see :func:`read_rows`)."""
    if not ended:   # the file's last line, without its "\n": whole, or the row being written when killed?
        try:
            cells = next(csv.reader([line], strict=True))
        except csv.Error:
            return None                                     # cut inside a quoted cell
        if len(cells) < len(COLUMNS):
            return None                                     # cut before its last cell
        if len(cells) == len(COLUMNS):
            try:
                _parse(COLUMNS[-1], cells[-1])
            except ValueError:
                return None                                 # cut inside its last cell (the wall clock)
    if _BAD_CHARS.search(line):
        raise _control_character(path, number, line)
    try:
        cells = next(csv.reader([line], strict=True))
    except csv.Error as exc:
        raise CommandLineError(f"{path}:{number}: not a CSV row ({exc})") from None
    if len(cells) != len(COLUMNS):
        raise CommandLineError(f"{path}:{number}: expected {len(COLUMNS)} cells, got {len(cells)}")
    try:
        return {c: _parse(c, v) for c, v in zip(COLUMNS, cells, strict=True)}
    except ValueError as exc:
        raise CommandLineError(f"{path}:{number}: {exc}") from None


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The finished rows of a ``runs.csv``, in file order.

    The file is checked as any user input; each problem is one line naming the file and line (exit 2):
    valid UTF-8, at most :data:`MAX_RUNS_CSV_BYTES` bytes and :data:`MAX_RUNS_CSV_ROWS` rows, the header of
    this version, and every cell of its column's kind: numbers finite and within the bound of their unit
    (core/numbers.py), durations, distances and counts >= 0, seeds whole numbers in [0, 2^63), a status a
    run ends with (:data:`STATUSES`), failure reasons of the missions' reason pattern or the
    ``EXCEPTION_<Name>`` of a run that raised, and no control character (:data:`_BAD_CHARS`) in any cell.

    Lines end at "\\n" only ("\\r\\n" too): a CR, form feed, U+2028 ... inside a line is a control
    character, refused, never the end of a row. The file's last line, when it does not end with "\\n", is
    kept when it is a whole row (every cell there and valid: the writer writes a row's cells in order, so
    a row cut short by a killed campaign with all its cells was cut in its last one, the wall clock, and
    its result is whole); otherwise (fewer cells, a quote left open, a last cell that is not a number) it
    is the row being written when the campaign was killed: left out, and its seed run again. No other line
    is ever left out. A seed found twice with the same result (the same run written twice) is kept once;
    twice with different results is refused, naming both lines (remove one, or start over with
    ``--fresh``)."""
    text = read_text(path, error=CommandLineError, max_bytes=MAX_RUNS_CSV_BYTES)
    rows: list[dict[str, Any]] = []
    seen: dict[int, tuple[int, dict[str, Any]]] = {}      # seed: (its first line, its row)
    for number, line, ended in _records(text):
        if number == 1:
            if _BAD_CHARS.search(line):
                raise _control_character(path, number, line, header=True)
            try:
                header = next(csv.reader([line], strict=True))
            except csv.Error:
                header = []
            if tuple(header) != COLUMNS:
                raise CommandLineError(f"{path}:1: not a runs.csv of this version (its header is "
                                       f"{_excerpt(line, 80)})")
            continue
        if number > MAX_RUNS_CSV_ROWS + 1:
            raise CommandLineError(f"{path}:{number}: more than {MAX_RUNS_CSV_ROWS} rows (a campaign has at "
                                   f"most {MAX_RUNS} runs)")
        row = _read_row(path, number, line, ended)
        if row is None:
            break       # the row being written when the campaign was killed
        seed = row["seed"]
        if seed in seen:
            first, previous = seen[seed]
            if deterministic_rows([previous]) != deterministic_rows([row]):
                raise CommandLineError(f"{path}:{number}: seed {seed} is also on line {first} "
                                       f"with a different result; remove one of them or use --fresh")
            continue   # the same run written twice: counted once
        seen[seed] = (number, row)
        rows.append(row)
    return rows


def write_rows(path: str | Path, rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Write a complete ``runs.csv`` (header and rows) atomically, and return its rows as read back.

    It is written as ``runs.csv.tmp`` and read back (:func:`read_rows`) before it is renamed over
    ``runs.csv`` (:func:`_replacing`: a symbolic link there is replaced, never written through): a file
    that would hold fewer runs than ``rows`` is refused and ``runs.csv`` left as it was, so a rewrite
    never loses a finished run."""
    path = Path(path)
    rows = list(rows)
    with _replacing(path) as (fh, tmp):
        fh.write(",".join(COLUMNS) + "\n")
        for row in rows:
            fh.write(format_row(row))
        fh.flush()
        back = read_rows(tmp)
        if len(back) < len({r["seed"] for r in rows}):
            raise CommandLineError(f"{path}: {len(rows)} runs to write, {len(back)} read back; the file is "
                                   "left as it was")
    return back


def deterministic_rows(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The rows without the wall-clock columns: what the same seeds must reproduce exactly."""
    return [{c: r[c] for c in COLUMNS if c not in WALL_COLUMNS} for r in rows]


# ---------------------------------------------------------------------------------------------------------
# The campaign's folder: files read as untrusted input, files written only in it
#
# The campaign's outputs (campaign.json, runs.csv when rewritten, summary.json, the figures) are written
# whole into a new file beside them and renamed over their name: a symbolic link at that name is replaced,
# its target never opened for writing. Replacing rather than refusing such a link: these files are rewritten
# whole anyway (nothing of the old one is kept), the rename is what makes the write atomic (a killed
# campaign never leaves half a summary), and the rename's own semantics are the check (an lstat before an
# open can be outrun by a swap). Two files are used in place, so a link there is refused instead (opened
# with O_NOFOLLOW): campaign.lock, which must stay the file a second campaign locks, and runs.csv while
# rows are appended to it; runs.csv is also input, read at the start only when it is a regular file.

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def _kind(path: Path) -> str | None:
    """What is at ``path`` itself (a link is not followed): None when nothing is."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise CommandLineError(f"{path}: cannot look at it: {exc.strerror}") from None
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISDIR(mode):
        return "directory"
    if stat.S_ISLNK(mode):
        return "symbolic link"
    return "FIFO" if stat.S_ISFIFO(mode) else "socket or device"


def _cannot_open(path: Path, exc: OSError) -> CommandLineError:
    why = {errno.ELOOP: "is a symbolic link; the campaign does not write through links in its folder",
           errno.EISDIR: "is a directory, not a file",
           errno.ENXIO: "is a FIFO or socket, not a regular file"}.get(exc.errno or 0)
    return CommandLineError(f"{path}: {why} (remove it)" if why else
                            f"{path}: cannot open it: {exc.strerror}")


def _no_directory(path: Path) -> None:
    if _kind(path) == "directory":
        raise CommandLineError(f"{path}: is a directory, not a file; the campaign writes a file there "
                               "(remove it)")


def _rename(source: Path, target: Path) -> None:
    try:
        os.replace(source, target)
    except OSError as exc:
        if exc.errno in (errno.EISDIR, errno.ENOTEMPTY, errno.EEXIST):
            raise CommandLineError(f"{target}: is a directory, not a file; the campaign writes a file there "
                                   "(remove it)") from None
        raise CommandLineError(f"{target}: cannot write it: {exc.strerror}") from None


@contextlib.contextmanager
def _replacing(path: Path) -> Iterator[tuple[Any, Path]]:
    """(a text file, its name): written, it is renamed over ``path`` (a link there is replaced, not
    followed). It is ``path.tmp``, made afresh (O_EXCL and O_NOFOLLOW): a stale one, left by a killed
    campaign (or a link planted there), is removed first, never written through."""
    tmp = path.with_name(path.name + ".tmp")
    _no_directory(tmp)
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, 0o666)
    except OSError as exc:
        raise _cannot_open(tmp, exc) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            yield fh, tmp
        _rename(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _write_text(path: Path, text: str) -> None:
    with _replacing(path) as (fh, _):
        fh.write(text)


def _open_to_append(path: Path) -> Any:
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | _NOFOLLOW | _CLOEXEC)
    except OSError as exc:
        raise _cannot_open(path, exc) from None
    return os.fdopen(fd, "a", encoding="utf-8", newline="")


def _draw_figures(rows: Sequence[Mapping[str, Any]], out: Path, docking: bool) -> list[Path]:
    """The campaign figures (:func:`iauv.tools.plots.campaign_figures`), drawn in a private folder made
    inside ``out`` (``mkdtemp``: new, ours, mode 0700; matplotlib saves by name and follows links) and each
    renamed over its name in ``out``: a link there is replaced, its target never written."""
    scratch = Path(tempfile.mkdtemp(prefix=".figures-", dir=out))
    try:
        placed = []
        for figure in campaign_figures(rows, scratch, docking=docking):
            _rename(figure, out / figure.name)
            placed.append(out / figure.name)
        return placed
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _read_campaign_json(path: Path) -> dict[str, Any]:
    """A ``campaign.json``: a JSON object of at most :data:`MAX_CAMPAIGN_JSON_BYTES` bytes; anything else
    (too large, not UTF-8, not JSON, nested too deep for the parser, not an object) is one line."""
    text = read_text(path, error=CommandLineError, max_bytes=MAX_CAMPAIGN_JSON_BYTES)
    try:
        value = json.loads(text)
    except (ValueError, RecursionError):
        value = None
    if not isinstance(value, dict):
        raise CommandLineError(f"{path}: not a campaign description; use --fresh to start over")
    return value


# ---------------------------------------------------------------------------------------------------------
# Statistics


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (Wilson 1927); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _distribution(values: Sequence[float]) -> dict[str, float | int | None]:
    if not values:
        return {"n": 0, "mean": None, "std": None, "p5": None, "p50": None, "p95": None,
                "min": None, "max": None}
    a = np.asarray(values, dtype=float)
    p5, p50, p95 = np.percentile(a, [5, 50, 95])
    std = float(a.std(ddof=1)) if a.size > 1 else None
    return {"n": int(a.size), "mean": float(a.mean()), "std": std, "p5": float(p5), "p50": float(p50),
            "p95": float(p95), "min": float(a.min()), "max": float(a.max())}


def campaign_statistics(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The campaign's statistics from its ``runs.csv`` rows (see the module docstring)."""
    n = len(rows)
    successes = sum(1 for r in rows if r["status"] == "SUCCESS")
    low, high = wilson_interval(successes, n)
    homed = [r for r in rows if r["homing_x_m"] is not None]
    homing: dict[str, Any] = {"n": len(homed)}
    for axis in ("x", "y", "z"):
        values = np.array([r[f"homing_{axis}_m"] for r in homed], dtype=float)
        homing[f"mean_{axis}_m"] = float(values.mean()) if values.size else None
        homing[f"sigma_{axis}_m"] = float(values.std(ddof=1)) if values.size > 1 else None
    yaw = np.array([r["homing_yaw_rad"] for r in homed], dtype=float)
    homing["mean_yaw_deg"] = float(np.degrees(yaw.mean())) if yaw.size else None
    homing["sigma_yaw_deg"] = float(np.degrees(yaw.std(ddof=1))) if yaw.size > 1 else None
    docking_times = [r["docking_time_s"] for r in rows if r["docking_time_s"] is not None]
    mission_times = [r["sim_time_s"] for r in rows if r["sim_time_s"] is not None]
    failed = [r for r in rows if r["status"] != "SUCCESS"]
    every: Counter[str] = Counter()
    for r in rows:
        every.update(set(filter(None, r["failure_reasons"].split(";"))))
    final = Counter((r["failure_reasons"].split(";")[-1] or "NONE") for r in failed)
    recovered: Counter[str] = Counter()
    for r in rows:
        recovered.update(set(recovered_reasons(r)))
    by_scenario = {name: _rate([r for r in rows if r["scenario"] == name])
                   for name in sorted({r["scenario"] for r in rows})}
    in_view = [panel_in_view(r) for r in rows]
    arm: dict[str, Any] = {"waypoints": sum(int(r["arm_waypoints"] or 0) for r in rows)}
    for key in ("estimate", "true"):
        weighted = [(r[f"arm_error_{key}_m"], int(r["arm_waypoints"] or 0)) for r in rows
                    if r[f"arm_error_{key}_m"] is not None]
        total = sum(k for _, k in weighted)
        arm[f"mean_{key}_m"] = sum(v * k for v, k in weighted) / total if total else None
        arm[f"worst_run_{key}_m"] = max((v for v, _ in weighted), default=None)
    return {
        "runs": n,
        "successes": successes,
        "success_rate": successes / n if n else None,
        "success_rate_ci95": [low, high],
        "by_scenario": by_scenario,
        "panel_in_view_at_start": _rate([r for r, v in zip(rows, in_view, strict=True) if v]),
        "panel_out_of_view_at_start": _rate([r for r, v in zip(rows, in_view, strict=True) if v is False]),
        "homing": homing,
        "docking_attempts_mean": float(np.mean([r["docking_attempts"] for r in rows])) if n else None,
        "docking_time_s": _distribution(docking_times),
        "mission_time_s": _distribution(mission_times),
        "arm_waypoint_error": arm,
        "failure_reasons": dict(sorted(every.items())),
        "final_failure_reasons": dict(sorted(final.items())),
        "recovered_failure_reasons": dict(sorted(recovered.items())),
    }


def recovered_reasons(row: Mapping[str, Any]) -> list[str]:
    """The failures of a run that the tree went on from (a retry, a selector, ``force_success``...): every
    reason of a run that succeeded, every reason but the last of a run that failed."""
    reasons = [r for r in (row["failure_reasons"] or "").split(";") if r]
    return reasons if row["status"] == "SUCCESS" else reasons[:-1]


def mission_docks(mission: Any) -> bool:
    """Whether a loaded mission docks (has a ``push`` into the funnels): only then do the paper's docking
    numbers (sec. VIII) compare with the campaign's."""
    return any(node.behaviour == "push" for node in mission.tree.walk())


def _rate(subset: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    ok = sum(1 for r in subset if r["status"] == "SUCCESS")
    return {"runs": len(subset), "successes": ok, "success_rate": ok / len(subset) if subset else None,
            "success_rate_ci95": list(wilson_interval(ok, len(subset)))}


def statistics_from_csv(path: str | Path) -> dict[str, Any]:
    return campaign_statistics(read_rows(path))


def summary_table(stats: Mapping[str, Any], *, docking: bool = True) -> str:
    """The campaign's numbers as a text table; with ``docking`` (the mission docks) the docking numbers
    too, beside the paper's. A mission that does not dock has no paper column."""
    h = stats["homing"]
    d = stats["docking_time_s"]

    def cm(v: float | None) -> str:
        return "-" if v is None else f"{100 * v:.2f} cm"

    def num(v: float | None, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    low, high = stats["success_rate_ci95"]
    rate = stats["success_rate"]
    ci = "-" if rate is None else f"{100 * rate:.1f} % ({100 * low:.1f}-{100 * high:.1f} %)"
    if not docking:
        lines = [("quantity", "this campaign"),
                 ("successes / runs", f"{stats['successes']} of {stats['runs']}"),
                 ("success rate (95 % CI)", ci),
                 ("mission time mean", num(stats["mission_time_s"]["mean"], ".1f") + " s")]
        return _table(lines + _reason_lines(stats, paper=False))
    lines = [
        ("quantity", "this campaign", "paper (sec. VIII)"),
        ("dockings / runs", f"{stats['successes']} of {stats['runs']}", "11 of 12"),
        ("success rate (95 % CI)", ci, "91.7 %"),
        ("homing sigma x", cm(h["sigma_x_m"]), "2.07 cm"),
        ("homing sigma y", cm(h["sigma_y_m"]), "3.76 cm"),
        ("homing sigma z", cm(h["sigma_z_m"]), "1.9 cm"),
        ("homing sigma yaw", num(h["sigma_yaw_deg"], ".2f") + (" deg" if h["sigma_yaw_deg"] else ""),
         "0.76 deg"),
        ("mean docking time", num(d["mean"], ".1f") + (" s" if d["mean"] is not None else ""), "115 s"),
        ("docking time p5 / p50 / p95",
         "-" if d["n"] == 0 else f"{d['p5']:.1f} / {d['p50']:.1f} / {d['p95']:.1f} s", "-"),
        ("mission time mean", num(stats["mission_time_s"]["mean"], ".1f") + " s", "-"),
    ]
    arm = stats.get("arm_waypoint_error") or {}
    if arm.get("waypoints"):
        estimate, true = (num(None if v is None else 1000 * v, ".1f")
                          for v in (arm["mean_estimate_m"], arm["mean_true_m"]))
        lines.append(("arm waypoint error, estimate / true",
                      f"{estimate} / {true} mm ({arm['waypoints']} waypoints)", "2 mm (estimate)"))
    return _table(lines + _reason_lines(stats, paper=True))


def _reason_lines(stats: Mapping[str, Any], *, paper: bool) -> list[tuple[str, ...]]:
    """Final reasons of the failed runs, and apart from them the failures that runs recovered from
    (counted in runs)."""
    out: list[tuple[str, ...]] = []
    for label, key, paper_value in (("failures (final reason)", "final_failure_reasons", "1"),
                                    ("recovered failures (runs)", "recovered_failure_reasons", "-")):
        reasons = stats.get(key) or {}
        if reasons:
            text = ", ".join(f"{k} x{v}" for k, v in reasons.items())
            out.append((label, text, paper_value) if paper else (label, text))
    return out


def _table(lines: Sequence[tuple[str, ...]]) -> str:
    columns = len(lines[0])
    widths = [max(len(row[i]) for row in lines) for i in range(columns)]
    out = [" | ".join(cell.ljust(widths[i]) for i, cell in enumerate(row)).rstrip() for row in lines]
    out.insert(1, "-+-".join("-" * w for w in widths))
    return "\n".join(out)


def campaign_header(summary: Mapping[str, Any]) -> str:
    """What the campaign was: mission, runs, the seed range, perception (and whose default it is),
    scenarios."""
    spec, seeds = summary["campaign"], summary["seeds"]
    perception = spec["perception"]
    whose = {"model": "the default of iauv campaign", "images": "the default of iauv run"}[perception]
    scenarios = ", ".join(Path(s).stem for s in spec["scenarios"]) or "the stub's default"
    return (f"campaign of {Path(spec['mission']).name}: {seeds['count']} runs, seeds {seeds['first']} to "
            f"{seeds['last']}, perception {perception} ({whose}), scenarios {scenarios}")


# ---------------------------------------------------------------------------------------------------------
# Running


class _Progress:
    """Campaign progress on stderr: in a terminal a ``rich`` progress bar (runs done, successes, failures
    by final reason, time left), redrawn in place; otherwise one status line every 5 s and at the end."""

    def __init__(self, total: int, done: int, successes: int, stream: Any, enabled: bool) -> None:
        self.total, self.done, self.successes = total, done, successes
        self.start_done = done
        self.stream = stream
        self.enabled = enabled
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.last_line = 0.0
        self.reasons: Counter[str] = Counter()
        self._bar: Progress | None = None
        if enabled and self.tty:
            self._bar = Progress(TextColumn("campaign"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[outcomes]}"), TextColumn("left"),
                                 TimeRemainingColumn(), console=Console(file=stream), transient=False)
            self._task = self._bar.add_task("runs", total=total, completed=done, outcomes=self._outcomes())
            self._bar.start()

    def _outcomes(self) -> str:
        failed = ", ".join(f"{reason} {n}" for reason, n in self.reasons.most_common())
        return f"{self.successes} succeeded" + (f", failed: {failed}" if failed else "")

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        if row["status"] == "SUCCESS":
            self.successes += 1
        else:
            self.reasons[(row.get("failure_reasons") or "").split(";")[-1] or row["status"]] += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, outcomes=self._outcomes())
            return
        now = time.perf_counter()
        new = self.done - self.start_done
        left = (now - self.t0) / new * (self.total - self.done) if new else float("nan")
        rate = 100.0 * self.successes / self.done
        text = (f"campaign: {self.done}/{self.total} runs, {self.successes} succeeded ({rate:.1f} %), "
                f"{_clock(left)} left")
        if self.reasons:
            text += "; failed: " + ", ".join(f"{reason} {n}" for reason, n in self.reasons.most_common())
        if now - self.last_line >= 5.0 or self.done == self.total:
            self.stream.write(text + "\n")
            self.last_line = now
            self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--:--"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def _worker_init(campaign_pid: int) -> None:
    """Workers leave Ctrl-C to the campaign process, which stops handing out trials and shuts them down,
    and die with the campaign process however it ends (tools/lifeline.py)."""
    die_with_parent(campaign_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_trials(jobs: Sequence[tuple]) -> list[dict[str, Any]]:
    """:func:`run_trial` of each job, in order (one task of the local pool)."""
    return [run_trial(*job) for job in jobs]


def _chunk_size(jobs: Sequence[tuple], workers: int) -> int:
    """Trials per pool task. A modelled docking run takes about 0.1 s of one core, short enough for the
    pool's per-task hand-over to cost a noticeable part of a core, so such runs go four to a task (while
    there are enough of them to keep every worker busy). Image runs take seconds: one to a task, so that
    Ctrl-C stops a campaign after little work."""
    if not jobs or any(job[3] != "model" for job in jobs):
        return 1
    return max(1, min(4, len(jobs) // (4 * workers)))


def _local_results(jobs: Sequence[tuple], workers: int) -> Iterator[dict[str, Any]]:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    if workers == 1:   # in this process: no pool to start
        for job in jobs:
            yield run_trial(*job)
        return
    size = _chunk_size(jobs, workers)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init, initargs=(os.getpid(),))
    try:
        queue = [list(jobs[i:i + size]) for i in range(0, len(jobs), size)]
        running = set()
        while queue or running:
            while queue and len(running) < 2 * workers:   # a bounded queue: Ctrl-C cancels little work
                running.add(pool.submit(run_trials, queue.pop(0)))
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                yield from future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def connect_scheduler(address: str) -> Any:
    """A ``distributed.Client`` on ``address``; a one-line :class:`CommandLineError` when dask is missing or
    no scheduler answers there."""
    try:
        from distributed import Client
    except ImportError:
        raise CommandLineError("--scheduler needs dask distributed: "
                               "pip install 'dask[distributed]'") from None
    try:
        from distributed.comm import parse_address
        from distributed.comm.addressing import parse_host_port

        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls"):   # fail fast on a refused connection, before a Client is made
            host, port = parse_host_port(location)
            socket.create_connection((host, port), timeout=5.0).close()
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise CommandLineError(f"--scheduler: cannot connect to '{address}': {text}") from None


def _dask_results(jobs: Sequence[tuple], client: Any) -> Iterator[dict[str, Any]]:
    from distributed import as_completed

    futures = [client.submit(run_trial, *job, pure=False) for job in jobs]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.cancel([f for f in futures if not f.done()])


def _make_dir(out_dir: Path) -> None:
    """``--out``, made with its parents (as ``iauv plot --out``) where it does not exist."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandLineError(f"--out: cannot make '{out_dir}': {exc.strerror}") from None


def _lock_dir(out_dir: Path) -> Any:
    """An exclusive lock on ``out_dir/campaign.lock`` (released when the returned file is closed), so two
    campaigns never write the same directory. The lock is held in place, so a link there is refused
    (O_NOFOLLOW), not replaced: a second campaign would lock the new file. A directory, FIFO ... there is
    refused too (O_NONBLOCK: opening a FIFO does not wait for a reader)."""
    import fcntl

    if out_dir.exists() and not out_dir.is_dir():
        raise CommandLineError(f"--out: '{out_dir}' exists and is not a directory")
    _make_dir(out_dir)
    path = out_dir / "campaign.lock"
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_NONBLOCK | _NOFOLLOW | _CLOEXEC, 0o666)
    except OSError as exc:
        raise _cannot_open(path, exc) from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise CommandLineError(f"{path}: is not a regular file (remove it)")
    handle = os.fdopen(fd, "w")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise CommandLineError(f"--out: another campaign is running in '{out_dir}'") from None
    return handle


def _prepare_dir(out_dir: Path, spec: CampaignSpec, fresh: bool) -> list[dict[str, Any]]:
    """Make ``out_dir`` ready; returns the rows already finished there (resumed campaign). Everything is
    checked before anything is written: a refused folder is left as it was."""
    if out_dir.exists() and not out_dir.is_dir():
        raise CommandLineError(f"--out: '{out_dir}' exists and is not a directory")
    _make_dir(out_dir)
    spec_path, runs_path = out_dir / "campaign.json", out_dir / "runs.csv"
    for name in ("campaign.json", "runs.csv", "summary.json"):   # (and the new files they are written as)
        _no_directory(out_dir / name)
        _no_directory(out_dir / f"{name}.tmp")
    spec_kind, runs_kind = _kind(spec_path), _kind(runs_path)
    rows: list[dict[str, Any]] = []
    # With --fresh, a link, FIFO ... at campaign.json or runs.csv is replaced by the new file below.
    if spec_kind is not None and not fresh:
        if spec_kind != "file":
            raise CommandLineError(f"{spec_path}: is a {spec_kind}, not a regular file; use --fresh to start "
                                   "over")
        previous = _read_campaign_json(spec_path)
        if previous != spec.key():
            changed = sorted(k for k in spec.key() if previous.get(k) != spec.key()[k]) or ["other keys"]
            raise CommandLineError(f"--out: '{out_dir}' holds a different campaign ({', '.join(changed)} "
                                   "differ); use another --out or --fresh to start over")
        if runs_kind is not None:
            if runs_kind != "file":
                # Its rows are the campaign's record, read here and appended to: never replaced unread.
                raise CommandLineError(f"{runs_path}: is a {runs_kind}, not a regular file; put the file "
                                       "itself there, or use --fresh to start over")
            rows = read_rows(runs_path)
    elif runs_kind is not None and not fresh:
        raise CommandLineError(f"--out: '{out_dir}' has a runs.csv but no campaign.json; use --fresh")
    # runs.csv first: a write that fails in between leaves the old campaign.json with the rows it had or
    # none (--fresh), never the new one with the rows of another campaign.
    write_rows(runs_path, rows)   # drops a cut-short last row
    _write_text(spec_path, json.dumps(spec.key(), indent=2) + "\n")
    return rows


def run_campaign(spec: CampaignSpec, runs: int, out_dir: str | Path, *, workers: int = 1,
                 scheduler: str | None = None, client: Any = None, fresh: bool = False,
                 progress: bool = True, stream: Any = None, plots: bool = True,
                 stop_after: int | None = None,
                 on_row: Callable[[dict[str, Any]], None] | None = None) -> CampaignResult:
    """Run (or resume) a campaign of ``runs`` trials into ``out_dir``.

    ``scheduler`` (an address) or ``client`` (a ``distributed.Client``) sends the trials to Dask instead of
    ``workers`` local processes. ``stop_after`` stops after that many new runs, as an interruption would
    (the result has ``interrupted=True``; a later call resumes). ``on_row`` is called with each new row.
    """
    if not 1 <= runs <= MAX_RUNS:
        raise CommandLineError(f"--runs: expected 1 to {MAX_RUNS} runs, got {runs}")
    if not 1 <= workers <= MAX_WORKERS:
        raise CommandLineError(f"--workers: expected 1 to {MAX_WORKERS} workers, got {workers}")
    _check_inputs(spec)
    if len(json.dumps(spec.key(), indent=2)) + 1 > MAX_CAMPAIGN_JSON_BYTES:   # (it must read back)
        raise CommandLineError(f"--scenario: {len(spec.scenarios)} scenario files are too many for one "
                               "campaign")
    out = Path(out_dir)
    seeds = [spec.first_seed + i for i in range(runs)]
    if seeds[-1] >= 2**63:
        raise CommandLineError("--seed: the campaign's seeds must stay below 2^63")
    own_client = None
    if scheduler is not None and client is None:
        own_client = client = connect_scheduler(scheduler)
    lock = None
    try:
        lock = _lock_dir(out)
        existing = _prepare_dir(out, spec, fresh)
        done_seeds = {r["seed"] for r in existing}
        jobs = [(spec.mission, spec.scenario_for(i), seed, spec.perception, spec.timeout_s)
                for i, seed in enumerate(seeds) if seed not in done_seeds]
        if stop_after is not None:
            interrupted = len(jobs) > stop_after
            jobs = jobs[:stop_after]
        else:
            interrupted = False
        wanted = set(seeds)
        in_range = [r for r in existing if r["seed"] in wanted]
        meter = _Progress(runs, len(in_range), sum(r["status"] == "SUCCESS" for r in in_range),
                          stream or sys.stderr, progress)
        results = _dask_results(jobs, client) if client is not None else _local_results(jobs, workers)
        new_rows: list[dict[str, Any]] = []
        try:
            with _open_to_append(out / "runs.csv") as fh:
                for row in results:
                    fh.write(format_row(row))
                    fh.flush()
                    new_rows.append(row)
                    meter.update(row)
                    if on_row is not None:
                        on_row(row)
        finally:
            meter.close()
            if hasattr(results, "close"):
                results.close()
        return finish_campaign(out, seeds, ran=len(new_rows), interrupted=interrupted, plots=plots,
                               campaign=spec.key(), finished=done_seeds | {r["seed"] for r in new_rows})
    finally:
        if own_client is not None:
            own_client.close()
        if lock is not None:
            lock.close()


def finish_campaign(out: Path, seeds: Sequence[int], *, ran: int = 0, interrupted: bool = False,
                    plots: bool = True, campaign: Mapping[str, Any] | None = None,
                    finished: Iterable[int] | None = None) -> CampaignResult:
    """Sort ``runs.csv`` by seed, read it back, write ``summary.json`` (and the plots) for ``seeds``.

    ``campaign`` is the campaign's key (default: read from ``campaign.json``); ``finished``, the seeds known
    to be in ``runs.csv``: when one is not read back from it, the file is left as it is (one line, exit 2)
    rather than rewritten without it."""
    runs_path = out / "runs.csv"
    rows = read_rows(runs_path)
    missing = set(finished or ()) - {r["seed"] for r in rows}
    if missing:
        raise CommandLineError(f"{runs_path}: {len(missing)} finished runs (seed {min(missing)} ...) were "
                               "not read back from it; it is left as it is")
    rows = write_rows(runs_path, sorted(rows, key=lambda r: r["seed"]))
    wanted = set(seeds)
    rows = [r for r in rows if r["seed"] in wanted]
    stats = campaign_statistics(rows)
    if campaign is None:
        campaign = _read_campaign_json(out / "campaign.json")
        if not isinstance(campaign.get("mission"), str):
            raise CommandLineError(f"{out / 'campaign.json'}: not a campaign description; use --fresh")
    docking = mission_docks(_mission(campaign["mission"]))
    # The seeds are one range, first to last (inclusive): S, S+1, ... S+N-1.
    summary = {"campaign": dict(campaign),
               "seeds": {"first": seeds[0], "last": seeds[-1], "count": len(seeds)},
               "complete": len(rows) == len(seeds), "docking": docking,
               "paper": PAPER if docking else None, "statistics": stats}
    # (allow_nan=False: summary.json is always valid JSON; the rows' numbers are bounded, read_rows)
    _write_text(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")
    figures: list[Path] = []
    if plots and rows and plotting_available():   # matplotlib is an optional extra
        figures = _draw_figures(rows, out, docking)
    return CampaignResult(out_dir=out, rows=rows, summary=summary, ran=ran, interrupted=interrupted,
                          figures=figures)


def _check_inputs(spec: CampaignSpec) -> None:
    if spec.perception not in ("images", "model"):
        raise CommandLineError(f"--perception: expected images or model, got '{spec.perception}'")
    if not Path(spec.mission).is_file():
        raise CommandLineError(f"no such mission file '{spec.mission}'")
    load_mission(spec.mission)   # a bad mission is a located error now, not N failed runs
    for scenario in spec.scenarios:
        if not Path(scenario).is_file():
            raise CommandLineError(f"--scenario: no such file '{scenario}'")
        name = _scenario(str(scenario)).name
        if _BAD_CHARS.search(name):   # (runs.csv refuses such a cell: the campaign could not read it back)
            raise CommandLineError(f"--scenario: '{scenario}': the scenario's name holds a control character")
    if spec.timeout_s is not None and not 0 < spec.timeout_s <= UNIT_BOUNDS["s"]:
        raise CommandLineError(f"--timeout-s: expected seconds in (0, {UNIT_BOUNDS['s']:g}], "
                               f"got {spec.timeout_s}")


# ---------------------------------------------------------------------------------------------------------
# Command line (registered by tools/cli.py)


def add_arguments(parser: Any) -> None:
    parser.add_argument("mission", help="mission file")
    parser.add_argument("--runs", type=int, required=True, help="number of runs (seeds S, S+1, ...)")
    parser.add_argument("--workers", type=int, default=max(1, min(os.cpu_count() or 1, 8)),
                        help="local worker processes (default: the CPU count, at most 8)")
    parser.add_argument("--scenario", action="append", default=[], metavar="FILE",
                        help="scenario file; give it several times to alternate scenarios run by run")
    parser.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--perception", choices=("images", "model"), default="model",
                        help="detections from the detection error model (default here: fast Monte Carlo "
                             "runs) or from rendered images and the real detectors (the default of iauv run)")
    parser.add_argument("--timeout-s", type=float, default=None, help="mission timeout per run (s)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (tcp://host:port)")
    parser.add_argument("--fresh", action="store_true", help="start over in DIR instead of resuming")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def main(args: Any) -> int:
    """``iauv campaign``: 0 when every run succeeded, 1 otherwise, 2 on bad input (raised)."""
    if not 0 <= args.seed < 2**63:
        raise CommandLineError(f"--seed: expected a whole number in [0, 2^63), got {args.seed}")
    if not args.out:
        raise CommandLineError("--out: give the folder to write the campaign to")
    spec = CampaignSpec(mission=args.mission, scenarios=tuple(args.scenario), perception=args.perception,
                        first_seed=args.seed, timeout_s=args.timeout_s)
    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)   # SIGTERM stops a campaign as Ctrl-C does
    try:
        result = run_campaign(spec, args.runs, args.out, workers=args.workers, scheduler=args.scheduler,
                              fresh=args.fresh, progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"iauv campaign: interrupted; finished runs are in {Path(args.out) / 'runs.csv'}; "
              "run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(campaign_header(result.summary))
    print(summary_table(result.summary["statistics"], docking=result.summary["docking"]))
    for figure in result.figures:
        print(f"figure: {figure}")
    stats = result.summary["statistics"]
    return 0 if stats["successes"] == stats["runs"] else 1


__all__ = ["COLUMNS", "PAPER", "STATUSES", "WALL_COLUMNS", "CampaignResult", "CampaignSpec",
           "campaign_header", "campaign_statistics", "connect_scheduler", "mission_docks",
           "recovered_reasons", "deterministic_rows", "finish_campaign",
           "panel_in_view", "read_rows", "row_from_summary", "run_campaign", "run_trial", "start_in_panel",
           "statistics_from_csv", "summary_table", "wilson_interval", "write_rows"]
