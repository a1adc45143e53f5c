"""Stopping a run cleanly on SIGINT and SIGTERM, recorded or not.

The first signal asks the run to stop at the next tick boundary: the runner halts the tree, runs the
cleanups (bounded by ``cleanup_timeout_s``), makes the vehicle safe, and the command writes its JSON summary
(status ``INTERRUPTED``) and closes its log. A further signal while that happens *shortens* the clean stop
(no more cleanup ticks; :meth:`executive.runner.MissionRunner.cut_cleanups`) but does not abandon it: the
vehicle is still made safe, the summary still written and the log still closed, so that it verifies. The
log's end segment records how many cleanup ticks ran, and the replay cuts at the same place.
SIGKILL remains the way to end a run at once.

::

    stop = CleanStop(runner)              # target: an object with ``stop_requested`` (default: itself)
    runner.add_observer(stop)
    with stop.signals():
        result = stop.run()               # an InterruptedResult when a signal stopped it
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from iauv.executive.report import json_safe


class RunInterrupted(Exception):  # noqa: N818 - it is a request, not an error
    """Raised from an observer to end a run at a tick boundary (SIGINT, SIGTERM)."""


@dataclass
class InterruptedResult:
    """What a run a signal stopped returns (the runner's RunResult has the same fields)."""

    status: str
    summary: dict[str, Any]
    report: Any = None

    @property
    def succeeded(self) -> bool:
        return False


def interrupted_result(runner: Any, vehicle: Any, signame: str) -> InterruptedResult:
    """Record the failure ``INTERRUPTED`` of a run a signal stopped, and summarise it like the runner."""
    now_s = float(runner.context.now_s())
    runner.report.add_failure(node="runner", reason="INTERRUPTED", message=f"stopped by {signame}", t_s=now_s)
    truth = getattr(vehicle, "truth", None)
    report = runner.report.as_dict()
    summary = json_safe({"mission": runner.mission.name, "status": "INTERRUPTED", "seed": runner.seed,
                         "sim_time_s": now_s, "ticks": runner.ticks, "phases": report["phases"],
                         "dockings": report["dockings"], "failures": report["failures"],
                         "world": truth() if callable(truth) else {}})
    return InterruptedResult(status="INTERRUPTED", summary=summary, report=runner.report)


class CleanStop:
    """Runner observer and signal handler: raise :class:`RunInterrupted` at the tick after a signal.

    ``target`` holds the ``stop_requested`` flag: the :class:`tools.recorder.Recorder` of a recorded run
    (which raises at the tick boundary itself, after writing the segment), or this object."""

    def __init__(self, runner: Any, target: Any = None) -> None:
        self.runner = runner
        self.target = self if target is None else target
        self.stop_requested: str | None = None
        self.signals_received = 0

    def __call__(self, info: Any) -> None:
        if self.target is self and self.stop_requested is not None:
            raise RunInterrupted(self.stop_requested)

    def handle(self, signum: int, frame: Any = None) -> None:
        """The signal handler (also callable directly)."""
        self.signals_received += 1
        if self.target.stop_requested is None and not self.runner.finishing:
            self.target.stop_requested = signal.Signals(signum).name
            self.runner.release_gate()      # a run held paused goes on to its next tick, and stops there
        else:                     # asked again, or while finishing: shorten the clean stop, never abandon it
            self.runner.cut_cleanups()

    @contextlib.contextmanager
    def signals(self) -> Iterator[CleanStop]:
        """While inside, SIGINT and SIGTERM go to :meth:`handle` (only in the main thread)."""
        previous = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                previous[sig] = signal.signal(sig, self.handle)
            except ValueError:    # not the main thread: signals stay as they are
                pass
        try:
            yield self
        finally:
            for sig, old in previous.items():
                signal.signal(sig, old)

    def run(self) -> Any:
        """Run the runner; a run a signal stopped returns its interrupted result (status INTERRUPTED)."""
        try:
            return self.runner.run()
        except RunInterrupted as exc:
            return interrupted_result(self.runner, getattr(self.runner.vehicle, "inner", self.runner.vehicle),
                                      str(exc))
