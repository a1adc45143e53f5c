"""The monitor's web server: the page, its static files, a JSON API and a Server-Sent-Events stream.

::

    with MonitorServer(source, host="127.0.0.1", port=0) as server:   # port 0: a free port
        print(server.url)                                             # http://127.0.0.1:PORT/
        ...

``source`` is a :class:`~iauv.tools.monitor.live.LiveMonitor` or a
:class:`~iauv.tools.monitor.playback.Playback`. Routes:

==========================  ==========================================================================
``GET /``                    the page (``static/index.html``); ``/static/NAME`` its script and style
``GET /api/tree``            the tree: mode, mission, nodes with their labels (pre-order)
``GET /api/state[?t=T]``     the current frame (live), or the frame at mission time T (replay)
``GET /events``              live frames as Server-Sent Events (``data: FRAME``; ``event: end`` last)
``POST /api/control``        ``{"action": "pause" | "resume" | "step"}`` or ``{"action": "speed", "value":
                             S | null}`` on a live simulated run
==========================  ==========================================================================

The standard library's ``ThreadingHTTPServer`` is enough here: one page or a few, on the loopback
interface, a frame at most five times a second; it adds no dependency. The server runs in a thread of its
own and every connection in a daemon thread; :meth:`MonitorServer.close` ends the event streams (after
their last frame), stops the server and joins its thread. It binds to 127.0.0.1 unless given another
host, and serves only the files of its own ``static`` folder.
"""

from __future__ import annotations

import json
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any
from urllib.parse import parse_qs, urlsplit

STATIC_FILES = {"index.html": "text/html; charset=utf-8", "monitor.js": "text/javascript; charset=utf-8",
                "monitor.css": "text/css; charset=utf-8"}
HEARTBEAT_S = 1.0


def _static(name: str) -> bytes:
    return resources.files("iauv.tools.monitor").joinpath("static", name).read_bytes()


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    protocol_version = "HTTP/1.1"
    timeout = 10          # an idle kept-alive connection closes (and its thread ends) after 10 s

    def log_message(self, format: str, *args: Any) -> None:   # noqa: A002 - the base class's name
        pass                                                  # the page's requests are not news

    # -- routing --------------------------------------------------------------------------------------
    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        url = urlsplit(self.path)
        query = {k: v[-1] for k, v in parse_qs(url.query).items()}
        source = self.server.source
        path = url.path
        if path == "/":
            path = "/static/index.html"
        if path.startswith("/static/") and path[len("/static/"):] in STATIC_FILES:
            name = path[len("/static/"):]
            self._send(HTTPStatus.OK, _static(name), STATIC_FILES[name])
        elif path == "/api/tree":
            self._json(HTTPStatus.OK, source.tree())
        elif path == "/api/state":
            try:
                self._json(HTTPStatus.OK, source.state(query))
            except ValueError as exc:
                self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})
        elif path == "/events" and getattr(source, "hub", None) is not None:
            self._events(source.hub)
        else:
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such page '{url.path}'"})

    def do_POST(self) -> None:  # noqa: N802
        if urlsplit(self.path).path != "/api/control":
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such page '{self.path}'"})
            return
        try:
            length = min(int(self.headers.get("Content-Length") or 0), 4096)
            body = json.loads(self.rfile.read(length) or b"{}")
            if not isinstance(body, dict):
                raise ValueError("expected a JSON object")
            answer = self.server.source.control_action(str(body.get("action")), body.get("value"))
            self._json(HTTPStatus.OK, answer)
        except (ValueError, TypeError) as exc:
            self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})

    # -- answers --------------------------------------------------------------------------------------
    def _send(self, code: HTTPStatus, data: bytes, kind: str) -> None:
        self.send_response(code)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(data)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(data)

    def _json(self, code: HTTPStatus, value: Any) -> None:
        self._send(code, json.dumps(value, separators=(",", ":")).encode(), "application/json")

    def _events(self, hub: Any) -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True
        sub = hub.subscribe()
        self.server.streams_open(+1)
        try:
            while True:
                data, ended = sub.take(HEARTBEAT_S)
                if ended:
                    self.wfile.write(b"event: end\ndata: {}\n\n")
                    self.wfile.flush()
                    return
                self.wfile.write(b"data: " + data + b"\n\n" if data is not None else b": waiting\n\n")
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError):
            return
        finally:
            hub.unsubscribe(sub)
            self.server.streams_open(-1)


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address: tuple[str, int], source: Any) -> None:
        super().__init__(address, _Handler)
        self.source = source
        self._streams = 0
        self._streams_lock = threading.Condition()

    def streams_open(self, delta: int) -> None:
        with self._streams_lock:
            self._streams += delta
            self._streams_lock.notify_all()

    def wait_streams_closed(self, timeout_s: float) -> None:
        with self._streams_lock:
            self._streams_lock.wait_for(lambda: self._streams == 0, timeout_s)


class MonitorServer:
    """Serve ``source`` on ``host:port`` (port 0: a free one) from a background thread."""

    def __init__(self, source: Any, *, host: str = "127.0.0.1", port: int = 0) -> None:
        self.source = source
        self._server = _Server((host, port), source)
        self.host, self.port = self._server.server_address[:2]
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="iauv-monitor", daemon=True)
        self._thread.start()
        self._closed = False

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in str(self.host) else self.host
        return f"http://{host}:{self.port}/"

    def close(self, *, drain_s: float = 2.0) -> None:
        """End the event streams (each sends its last frame first), stop serving, join the thread."""
        if self._closed:
            return
        self._closed = True
        hub = getattr(self.source, "hub", None)
        if hub is not None:
            hub.close()
            self._server.wait_streams_closed(drain_s)
        self._server.shutdown()
        self._server.server_close()
        self._thread.join()

    def serve_until_interrupted(self) -> None:
        """Block until Ctrl-C (``iauv monitor LOG``)."""
        try:
            while self._thread.is_alive():
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass

    def __enter__(self) -> MonitorServer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
