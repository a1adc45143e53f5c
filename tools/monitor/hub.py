"""The hand-over of frames from the run's thread to the page connections' threads.

The run publishes each new frame (:meth:`Hub.publish`); every connected page has a :class:`Subscriber`
that holds only the newest frame not yet sent, so a slow page skips frames instead of queueing them and
the run never waits for a page. :meth:`Hub.close` wakes every subscriber for the last frame and the end.
"""

from __future__ import annotations

import json
import threading
from typing import Any


class Subscriber:
    """One connected page: the newest frame not yet sent to it."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._pending: bytes | None = None
        self.closed = False

    def offer(self, data: bytes | None, *, close: bool = False) -> None:
        with self._cond:
            if data is not None:
                self._pending = data
            self.closed = self.closed or close
            self._cond.notify_all()

    def take(self, timeout_s: float) -> tuple[bytes | None, bool]:
        """The next frame to send (None on timeout), and whether the stream has ended."""
        with self._cond:
            if self._pending is None and not self.closed:
                self._cond.wait(timeout_s)
            data, self._pending = self._pending, None
            return data, self.closed and data is None


class Hub:
    """Frames from one publisher to any number of subscribers."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.clients: list[Subscriber] = []
        self.latest: dict[str, Any] | None = None
        self._latest_bytes: bytes | None = None
        self.closed = False

    def subscribe(self) -> Subscriber:
        sub = Subscriber()
        with self._lock:
            if self._latest_bytes is not None:
                sub.offer(self._latest_bytes)
            if self.closed:
                sub.offer(None, close=True)
            self.clients = [*self.clients, sub]
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        with self._lock:
            self.clients = [c for c in self.clients if c is not sub]

    def publish(self, frame: dict[str, Any]) -> None:
        data = json.dumps(frame, separators=(",", ":"), allow_nan=False).encode()
        with self._lock:
            self.latest, self._latest_bytes = frame, data
            clients = self.clients
        for sub in clients:
            sub.offer(data)

    def close(self) -> None:
        with self._lock:
            self.closed = True
            clients = self.clients
        for sub in clients:
            sub.offer(None, close=True)
