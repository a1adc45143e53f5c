"""Live view: a run's channels served over the Foxglove WebSocket protocol while the mission runs.

::

    iauv run missions/dock.yaml --live            # ws://127.0.0.1:8765, paced to real time
    iauv run --live 9000 --rate 4                 # another port, four times real time
    iauv run --live 0 --live-host 0.0.0.0         # any free port (printed), on every interface

Open Foxglove, "Open connection", Foxglove WebSocket, the printed address. The server is foxglove-sdk's
(:func:`foxglove.start_server`) on a context of its own, and serves the channels a log holds: the log's
own (``/iauv/tree``, ``/iauv/tick`` with the reads, ``/iauv/truth``), then the Foxglove channels of
``tools/foxglove_channels.py``; what a log holds once (the tree, the scene) is sent again every second of
mission time, for a client that connects late. Without ``--live`` nothing listens; with it the server binds to
127.0.0.1 unless ``--live-host`` says otherwise, and stops when the run ends.

The simulated clock runs far faster than real time; :class:`Pacer` (a runner observer) sleeps after each
tick so that mission time advances at ``rate`` times the wall clock. Message times are mission times
(from 0 s).
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import foxglove
import orjson

from iauv.errors import CommandLineError
from iauv.tools.arguments import port, time_factor
from iauv.tools.foxglove_channels import FoxgloveOptions
from iauv.tools.log_schemas import SCHEMAS

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
LATCHED = ("/iauv/tree", "/scene")   # written once in a log; served again every second of mission time


class LiveServer:
    """A Foxglove WebSocket server as a channel sink (``add_channel`` / ``write``)."""

    def __init__(self, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, name: str = "iauv") -> None:
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types for a busy port
            raise CommandLineError(f"--live: cannot serve on {host}:{port}: {exc}") from None
        self.host = host
        self.channels: dict[str, foxglove.Channel] = {}
        self.repeat_period_s = 1.0
        self.linger_s = 0.5               # after the run, before the server stops
        self.report: Callable[[str], None] | None = None
        self._latched: dict[str, bytes] = {}
        self._next_repeat_s = 0.0

    @property
    def port(self) -> int:
        return int(self.server.port)

    def add_channel(
        self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes, message_encoding: str
    ) -> None:
        if topic in self.channels:
            return
        schema = foxglove.Schema(name=schema_name, encoding=schema_encoding, data=schema_data)
        self.channels[topic] = foxglove.Channel(
            topic, schema=schema, message_encoding=message_encoding, context=self.context
        )

    def write(self, topic: str, t_s: float, message: bytes) -> None:
        stamp_ns = int(round(t_s * 1e9)) if t_s > 0.0 else 0
        self.channels[topic].log(message, log_time=stamp_ns)
        if topic in LATCHED:
            self._latched[topic] = message
        elif t_s >= self._next_repeat_s:       # the messages written once, again for clients that came later
            self._next_repeat_s = t_s + self.repeat_period_s
            for latched, data in self._latched.items():
                self.channels[latched].log(data, log_time=stamp_ns)

    def stop(self) -> None:
        for channel in self.channels.values():
            channel.close()
        self.server.stop()


class LogMirror:
    """A recorder listener that sends the log's own channels to live sinks (the MCAP sink writes them to
    the file itself): the tree once, each segment's message with its reads, the truth when sampled."""

    def __init__(self, tree: Sequence[Mapping[str, Any]], sinks: Sequence[Any]) -> None:
        self.sinks = list(sinks)
        self._tree = {"nodes": list(tree)}
        self._started = False
        for sink in self.sinks:
            for topic, schema in SCHEMAS.items():
                sink.add_channel(
                    topic, topic.strip("/").replace("/", "."), "jsonschema", orjson.dumps(schema), "json"
                )

    def _write(self, topic: str, t_s: float, value: Any) -> None:
        data = orjson.dumps(value, default=str, option=orjson.OPT_SERIALIZE_NUMPY)
        for sink in self.sinks:
            sink.write(topic, t_s, data)

    def __call__(self, msg: Mapping[str, Any], segment: Any, truth: Any) -> None:
        t_s = float(msg["t_s"])
        if not self._started:
            self._started = True
            self._write("/iauv/tree", 0.0, self._tree)
        if truth is not None:
            self._write("/iauv/truth", t_s, {"segment": msg["segment"], "truth": truth})
        self._write("/iauv/tick", t_s, {**msg, "reads": getattr(segment, "reads", {})})


class Pacer:
    """A runner observer that keeps mission time at ``rate`` times the wall clock (sleeping after ticks
    that ran ahead; a slow tick is not made up for by running later ticks faster than the simulator)."""

    def __init__(self, rate: float = 1.0, *, sleep: Callable[[float], None] = time.sleep) -> None:
        if not rate > 0:
            raise ValueError("rate must be positive")
        self.rate = float(rate)
        self._sleep = sleep
        self._start: tuple[float, float] | None = None  # (mission time, wall time) at the first tick

    def __call__(self, info: Any) -> None:
        now = time.perf_counter()
        if self._start is None:
            self._start = (float(info.t_s), now)
            return
        t0, wall0 = self._start
        ahead_s = wall0 + (float(info.t_s) - t0) / self.rate - now
        if ahead_s > 0.0:
            self._sleep(ahead_s)
        elif ahead_s < -1.0:  # fell behind by more than a second: pace from here on
            self._start = (float(info.t_s), now)


@contextlib.contextmanager
def serving(
    port: int | None, host: str = DEFAULT_HOST, report: Callable[[str], None] | None = None
) -> Iterator[list[LiveServer]]:
    """The live sinks of a run: none when ``port`` is None (nothing listens), else one server, stopped on
    the way out. The address is reported through ``report`` (port 0: the free port the system chose)."""
    if port is None:
        yield []
        return
    server = LiveServer(host=host, port=port)
    server.report = report
    try:
        yield [server]
    finally:
        time.sleep(server.linger_s)      # the last messages still on their way to slow clients
        server.stop()


def announce(sinks: Sequence[Any]) -> None:
    """Report the live servers' addresses, once their channels exist (a client that connects then is
    advertised every channel at once)."""
    for sink in sinks:
        report = getattr(sink, "report", None)
        if report is not None:
            report(f"serving the run to Foxglove on ws://{sink.host}:{sink.port}")


def rate(text: str) -> float:
    """``--rate R``: mission seconds per wall-clock second (:func:`iauv.tools.arguments.time_factor`)."""
    return time_factor(text)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``iauv run`` for the Foxglove channels and the live server."""
    parser.add_argument(
        "--live",
        nargs="?",
        type=port,
        const=DEFAULT_PORT,
        default=None,
        metavar="PORT",
        help=f"serve the run over the Foxglove WebSocket protocol (port {DEFAULT_PORT}; 0: any "
        "free port), paced by --rate",
    )
    parser.add_argument(
        "--live-host",
        default=DEFAULT_HOST,
        metavar="HOST",
        help=f"the address the live server binds to (default {DEFAULT_HOST})",
    )
    parser.add_argument(
        "--rate",
        type=rate,
        default=1.0,
        help="with --live: mission seconds per wall-clock second (default 1, real time)",
    )
    parser.add_argument(
        "--images-hz",
        type=images_hz,
        default=1.0 / FoxgloveOptions().image_period_s,
        metavar="HZ",
        help="camera images in the log and live view per second and camera "
        "(default 2; 0: none; none with --perception model)",
    )


def images_hz(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(
            f"invalid image rate '{text}': expected a number >= 0 (0: no images)"
        )
    return value


def foxglove_options(args: argparse.Namespace) -> FoxgloveOptions:
    hz = float(getattr(args, "images_hz", 0.0) or 0.0)
    return FoxgloveOptions(image_period_s=1.0 / hz if hz > 0 else None)
