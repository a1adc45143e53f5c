"""The monitor's commands: watching a run (``iauv run --monitor``, the terminal's live tree), replaying a
log in the page (``iauv monitor LOG``) and drawing a tree at one time of a log (``iauv show --at``).

::

    iauv run MISSION --monitor [PORT] [--paused] [--speed X]   # PORT 0 or none: a free port
    iauv monitor LOG [--port N] [--host H]
    iauv show MISSION --log LOG --at T [--format ascii|unicode]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, TextIO

from rich.console import Console

from iauv.errors import CommandLineError
from iauv.executive.display import build_for_display, describe_nodes, render, text_tree
from iauv.executive.loader import load_mission
from iauv.tools.arguments import mission_time_s, port, time_factor
from iauv.tools.logcheck import log_content
from iauv.tools.monitor.live import LiveMonitor, RunControl
from iauv.tools.monitor.playback import Playback
from iauv.tools.monitor.server import MonitorServer
from iauv.tools.monitor.terminal import LiveTree, status_lines
from iauv.tools.recorder import read_log


def speed(text: str) -> float:
    """A pace for a watched run: mission seconds per wall-clock second (0: as fast as it can)."""
    return time_factor(text, what="speed", zero="as fast as it can")


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """``iauv run``'s monitor options."""
    parser.add_argument("--monitor", nargs="?", type=port, const=0, default=None, metavar="PORT",
                        help="serve a live monitor page on 127.0.0.1:PORT (no PORT: a free one)")
    parser.add_argument("--paused", action="store_true",
                        help="with --monitor: hold the run before its first tick until the page resumes it")
    parser.add_argument("--speed", type=speed, default=None, metavar="X",
                        help="with --monitor: mission seconds per wall-clock second (default 1; 0: as fast "
                             "as it can; the page can change it)")


class RunWatch:
    """What watches a run from outside: the monitor page (``--monitor``) and the terminal's live tree
    (stderr a terminal, not ``--quiet``). ``draws_tree`` tells the caller to leave out progress lines."""

    def __init__(self, *, monitor_port: int | None = None, paused: bool = False,
                 speed: float | None = None, quiet: bool = False, stream: TextIO | None = None,
                 host: str = "127.0.0.1") -> None:
        if paused and monitor_port is None:
            raise CommandLineError("--paused: only with --monitor (the page resumes the run)")
        if speed is not None and monitor_port is None:
            raise CommandLineError("--speed: only with --monitor")
        self.speed = 1.0 if speed is None else (speed or None)
        self.monitor_port = monitor_port
        self.paused = paused
        self.host = host
        self.stream = stream or sys.stderr
        self.draws_tree = not quiet and bool(getattr(self.stream, "isatty", lambda: False)())

    def run(self, runner: Any, vehicle: Any, start: Callable[[], Any]) -> Any:
        """Attach to ``runner`` (watching ``vehicle``, the device itself, not a recording proxy of it), call
        ``start()`` (which runs it) and detach; returns its result."""
        tree = LiveTree(runner, self.stream) if self.draws_tree else None
        if tree is not None:
            runner.add_observer(tree)
        server = live = None
        if self.monitor_port is not None:
            control = RunControl(paused=self.paused, speed=self.speed)
            live = LiveMonitor(runner, vehicle, control)
            runner.add_observer(live)
            runner.set_gate(control, release=control.close)
            try:
                server = MonitorServer(live, host=self.host, port=self.monitor_port)
            except OSError as exc:
                raise CommandLineError(f"--monitor: cannot listen on {self.host}:{self.monitor_port}: "
                                       f"{exc.strerror}") from None
            held = " (paused: press Resume or Step on the page)" if self.paused else ""
            print(f"iauv monitor: {server.url}{held}", file=self.stream, flush=True)
        result: Any = None
        try:
            result = start()
            return result
        finally:
            if tree is not None:
                tree.finish(result)
            if live is not None and server is not None:
                live.finish(result)
                server.close()


# ---------------------------------------------------------------------------------------------------------
# iauv monitor LOG


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="an MCAP log written by 'iauv run --log'")
    parser.add_argument("--port", type=port, default=0, help="port to serve on (default: a free one)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")


def main(args: argparse.Namespace, *, ready: Callable[[MonitorServer], None] | None = None) -> int:
    path = Path(args.log)
    if not path.is_file():
        raise CommandLineError(f"monitor: no such log '{args.log}'")
    log = read_log(path)
    with log_content(path, "monitor"):
        playback = Playback(log)
    try:
        server = MonitorServer(playback, host=args.host, port=args.port)
    except OSError as exc:
        raise CommandLineError(f"--port: cannot listen on {args.host}:{args.port}: {exc.strerror}") from None
    try:
        print(f"iauv monitor: {server.url} (replay of {path.name}; Ctrl-C to stop)", file=sys.stderr,
              flush=True)
        if ready is not None:
            ready(server)
        server.serve_until_interrupted()
    finally:
        server.close()
    return 0


# ---------------------------------------------------------------------------------------------------------
# iauv show MISSION [--log LOG --at T]


def add_show_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--log", metavar="LOG", help="with --at: colour the nodes by their status in LOG")
    parser.add_argument("--at", type=mission_time_s, metavar="T",
                        help="mission time (s) of the statuses to show")


def show(args: argparse.Namespace, out: TextIO | None = None) -> int:
    out = out or sys.stdout
    mission = load_mission(args.mission)
    if (args.log is None) != (args.at is None):
        raise CommandLineError("show: --log and --at go together")
    if args.log is None:
        out.write(render(mission, args.format))
        return 0
    if args.format not in ("ascii", "unicode"):
        raise CommandLineError("show: --at draws text; use --format ascii or unicode")
    if not Path(args.log).is_file():
        raise CommandLineError(f"--log: no such log '{args.log}'")
    log = read_log(args.log)
    built = build_for_display(mission)
    entries = describe_nodes(built)
    if [e["name"] for e in entries] != [n["name"] for n in log.tree]:
        raise CommandLineError(f"--log: the log's tree is not the tree of {args.mission}")
    with log_content(args.log, "monitor"):
        frame = Playback(log).at(args.at)
    lines = text_tree(built, args.format, frame["status"], entries)
    reasons = {f["index"]: f"!! {f['reason']}: {f['message']}" for f in frame["failures"]
               if f["index"] is not None and frame["status"][f["index"]] == "FAILURE"}
    lines = [replace(line, text=f"{line.text}  {reasons[line.index]}") if line.index in reasons else line
             for line in lines]
    console = Console(file=out, highlight=False, soft_wrap=True)
    console.print(f"t = {args.at:g} s, phase {frame['phase'] or '-'}", markup=False)
    console.print(status_lines(lines))
    return 0
