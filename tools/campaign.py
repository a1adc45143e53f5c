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
run again (a row cut short by a killed process is dropped and its seed re-run), and ``--runs`` may be larger
than before to extend the campaign. A ``DIR`` holding a different campaign is an error (exit 2) unless
``--fresh`` is given, which starts over. Ctrl-C or SIGTERM stops the campaign (exit 130): the finished rows
stay in ``runs.csv``, the trials in flight are dropped. A ``campaign.lock`` file lock keeps a second
campaign out of a directory in use (exit 2).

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

import csv
import io
import json
import math
import os
import signal
import socket
import sys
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
from iauv.executive.model import Mission
from iauv.numbers import UNIT_BOUNDS
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.lifeline import die_with_parent
from iauv.tools.plots import campaign_figures, plotting_available
from iauv.tools.start_pose import panel_in_view, start_in_panel
from iauv.vehicles.stub.scenario import Scenario, load_scenario
from iauv.yamlsrc import read_text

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
#: Bounds of a campaign's command-line values and of the runs.csv it reads back.
MAX_RUNS = 1_000_000
MAX_WORKERS = 256
MAX_RUNS_CSV_BYTES = 1 << 30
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
        row.update(seed=seed, status="ERROR", dockings=0, docking_attempts=0, arm_waypoints=0,
                   failure_reasons=f"EXCEPTION_{type(exc).__name__}")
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


def _parse(name: str, text: str) -> Any:
    if name in _FLOAT_COLUMNS:
        if text == "":
            return None
        value = float(text)
        if not math.isfinite(value):
            raise ValueError(f"'{name}' is not a finite number: {text[:40]!r}")
        return value
    if name in _INT_COLUMNS:
        if text == "" and name != "seed":
            return None     # (an ERROR row written before its counts were zeros)
        return int(text)
    return text


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The complete rows of a ``runs.csv``; a last line cut short (a killed campaign) is left out.

    The file is checked as any user input: valid UTF-8, the header of this version, every cell of the
    right type (finite numbers, seeds in [0, 2^63)), one row a seed. A seed found twice with the same
    result (the same run written twice) is kept once; twice with different results is refused, naming both
    lines (remove one, or start over with ``--fresh``)."""
    text = read_text(path, error=CommandLineError, max_bytes=MAX_RUNS_CSV_BYTES)
    lines = text.splitlines(keepends=True)
    if not lines:
        return []
    header = next(csv.reader([lines[0]]))
    if tuple(header) != COLUMNS:
        raise CommandLineError(f"{path}: not a runs.csv of this version (columns {','.join(header)})")
    rows = []
    first_line: dict[int, int] = {}
    for number, line in enumerate(lines[1:], start=2):
        if not line.endswith("\n"):
            break   # the row being written when the campaign was killed
        try:
            cells = next(csv.reader([line]))
        except (csv.Error, StopIteration):
            raise CommandLineError(f"{path}:{number}: not a CSV row") from None
        if len(cells) != len(COLUMNS):
            raise CommandLineError(f"{path}:{number}: expected {len(COLUMNS)} cells, got {len(cells)}")
        try:
            row = {c: _parse(c, v) for c, v in zip(COLUMNS, cells, strict=True)}
        except ValueError as exc:
            raise CommandLineError(f"{path}:{number}: {exc}") from None
        seed = row["seed"]
        if not 0 <= seed < 2**63 or not row["status"]:
            raise CommandLineError(f"{path}:{number}: a seed in [0, 2^63) and a status are needed")
        if seed in first_line:
            previous = rows[[r["seed"] for r in rows].index(seed)]
            if deterministic_rows([previous]) != deterministic_rows([row]):
                raise CommandLineError(f"{path}:{number}: seed {seed} is also on line {first_line[seed]} "
                                       f"with a different result; remove one of them or use --fresh")
            continue   # the same run written twice: counted once
        first_line[seed] = number
        rows.append(row)
    return rows


def write_rows(path: str | Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """Write a complete ``runs.csv`` (header and rows) atomically."""
    path = Path(path)
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(COLUMNS) + "\n")
        for row in rows:
            fh.write(format_row(row))
    os.replace(tmp, path)


def deterministic_rows(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The rows without the wall-clock columns: what the same seeds must reproduce exactly."""
    return [{c: r[c] for c in COLUMNS if c not in WALL_COLUMNS} for r in rows]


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
    campaigns never write the same directory."""
    import fcntl

    if out_dir.exists() and not out_dir.is_dir():
        raise CommandLineError(f"--out: '{out_dir}' exists and is not a directory")
    _make_dir(out_dir)
    handle = open(out_dir / "campaign.lock", "w")  # noqa: SIM115 - held for the whole campaign
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise CommandLineError(f"--out: another campaign is running in '{out_dir}'") from None
    return handle


def _prepare_dir(out_dir: Path, spec: CampaignSpec, fresh: bool) -> list[dict[str, Any]]:
    """Make ``out_dir`` ready; returns the rows already finished there (resumed campaign)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise CommandLineError(f"--out: '{out_dir}' exists and is not a directory")
    _make_dir(out_dir)
    spec_path, runs_path = out_dir / "campaign.json", out_dir / "runs.csv"
    rows: list[dict[str, Any]] = []
    if spec_path.is_file() and not fresh:
        try:
            previous = json.loads(spec_path.read_text(encoding="utf-8"))
        except ValueError:
            raise CommandLineError(f"{spec_path}: not a campaign description; "
                                   "use --fresh to start over") from None
        if not isinstance(previous, dict):
            raise CommandLineError(f"{spec_path}: not a campaign description; use --fresh to start over")
        if previous != spec.key():
            changed = sorted(k for k in spec.key() if previous.get(k) != spec.key()[k])
            raise CommandLineError(f"--out: '{out_dir}' holds a different campaign ({', '.join(changed)} "
                                   "differ); use another --out or --fresh to start over")
        if runs_path.is_file():
            rows = read_rows(runs_path)
    elif runs_path.is_file() and not fresh:
        raise CommandLineError(f"--out: '{out_dir}' has a runs.csv but no campaign.json; use --fresh")
    spec_path.write_text(json.dumps(spec.key(), indent=2) + "\n", encoding="utf-8")
    write_rows(runs_path, rows)   # drops a cut-short last row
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
        in_range = [r for r in existing if r["seed"] in set(seeds)]
        meter = _Progress(runs, len(in_range), sum(r["status"] == "SUCCESS" for r in in_range),
                          stream or sys.stderr, progress)
        results = _dask_results(jobs, client) if client is not None else _local_results(jobs, workers)
        new_rows: list[dict[str, Any]] = []
        try:
            with open(out / "runs.csv", "a", encoding="utf-8", newline="") as fh:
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
        return finish_campaign(out, seeds, ran=len(new_rows), interrupted=interrupted, plots=plots)
    finally:
        if own_client is not None:
            own_client.close()
        if lock is not None:
            lock.close()


def finish_campaign(out: Path, seeds: Sequence[int], *, ran: int = 0, interrupted: bool = False,
                    plots: bool = True) -> CampaignResult:
    """Sort ``runs.csv`` by seed, read it back, write ``summary.json`` (and the plots) for ``seeds``."""
    runs_path = out / "runs.csv"
    rows = sorted(read_rows(runs_path), key=lambda r: r["seed"])
    write_rows(runs_path, rows)
    wanted = set(seeds)
    rows = [r for r in read_rows(runs_path) if r["seed"] in wanted]
    stats = campaign_statistics(rows)
    campaign = json.loads((out / "campaign.json").read_text(encoding="utf-8"))
    docking = mission_docks(_mission(campaign["mission"]))
    # The seeds are one range, first to last (inclusive): S, S+1, ... S+N-1.
    summary = {"campaign": campaign,
               "seeds": {"first": seeds[0], "last": seeds[-1], "count": len(seeds)},
               "complete": len(rows) == len(seeds), "docking": docking,
               "paper": PAPER if docking else None, "statistics": stats}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    figures: list[Path] = []
    if plots and rows and plotting_available():   # matplotlib is an optional extra
        figures = campaign_figures(rows, out, docking=docking)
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
        _scenario(str(scenario))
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


__all__ = ["COLUMNS", "PAPER", "WALL_COLUMNS", "CampaignResult", "CampaignSpec",
           "campaign_header", "campaign_statistics", "connect_scheduler", "mission_docks",
           "recovered_reasons", "deterministic_rows", "finish_campaign",
           "panel_in_view", "read_rows", "row_from_summary", "run_campaign", "run_trial", "start_in_panel",
           "statistics_from_csv", "summary_table", "wilson_interval", "write_rows"]
