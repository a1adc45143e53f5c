"""What a run prints on stderr while it goes: one format, one switch.

Two sources write lines while a mission runs: the runner's progress lines (phases entered, the active
branch, the outcome; :meth:`iauv.executive.runner.MissionRunner.run`) and the messages of the mission's
``log`` behaviours and other behaviours' warnings (the ``iauv.mission`` logger). Both are printed in the
runner's format (:func:`iauv.executive.runner.progress_line`), the mission time first::

    [    0.0 s] mission dock, scenario tank_current, seed 3, perception model
    [   12.0 s] phase Approach | Docking mission > Approach > go_to_approach_waypoint
    [   14.2 s] log: waiting for the current to settle
    [   15.0 s] warning: stow_arm: jaw marker not seen; going on with the hall sensors alone

and ``--quiet`` silences both. :func:`run_output` is the switch: it returns the sink to hand to the runner
(None when quiet) and points the ``iauv.mission`` logger's one console handler at the same sink (or at
nothing). A log record carries its mission time in the ``mission_time_s`` attribute
(``LOG.info("%s", text, extra={"mission_time_s": t})``); one without it is printed without a time.

The handler is installed once per process and re-pointed on every call, so calling :func:`run_output`
for each run (as tests of the command line do) never stacks handlers; records still propagate to the
root logger, where pytest's ``caplog`` finds them.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable
from typing import Any

from iauv.executive.runner import progress_line

MISSION_LOGGER = "iauv.mission"

Sink = Callable[[str], None]


def print_progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class ProgressLogHandler(logging.Handler):
    """Prints log records as progress lines: ``[  t s] log: message`` (``warning:``, ``error:`` above
    INFO); drops them while its sink is None."""

    def __init__(self, sink: Sink | None = None) -> None:
        super().__init__(level=logging.INFO)
        self.sink = sink

    def emit(self, record: logging.LogRecord) -> None:
        if self.sink is None:
            return
        try:
            word = "log" if record.levelno <= logging.INFO else record.levelname.lower()
            text = f"{word}: {record.getMessage()}"
            t_s = getattr(record, "mission_time_s", None)
            self.sink(progress_line(t_s, text) if t_s is not None else text)
        except Exception:  # noqa: BLE001 - logging's own contract: report, never raise
            self.handleError(record)


_HANDLER = ProgressLogHandler()


def run_output(quiet: bool, sink: Sink = print_progress) -> Sink | None:
    """Point the progress lines and the mission's log lines at ``sink``, or nowhere when ``quiet``.
    Returns the progress sink for the runner (None when quiet)."""
    logger = logging.getLogger(MISSION_LOGGER)
    if _HANDLER not in logger.handlers:
        logger.addHandler(_HANDLER)   # also keeps logging's last-resort printer away when quiet
    if logger.level == logging.NOTSET or logger.level > logging.INFO:
        logger.setLevel(logging.INFO)
    _HANDLER.sink = None if quiet else sink
    return _HANDLER.sink


def scenario_entry(scenario: Any, scenario_file: str | None) -> dict[str, str | None]:
    """The run summary's ``scenario``: the scenario's name (the stub's ``default`` when no file is given)
    and the file it came from."""
    return {"name": getattr(scenario, "name", None), "file": scenario_file}


def run_header(mission: str, scenario: dict[str, str | None], seed: int, perception: str) -> str:
    """The first progress line of a run: what runs, under which scenario, from which seed."""
    where = scenario["name"] or "-"
    if scenario["file"]:
        where += f" ({scenario['file']})"
    return progress_line(0.0, f"mission {mission}, scenario {where}, seed {seed}, perception {perception}")
