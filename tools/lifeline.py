"""Worker processes that die with the process that started them, whatever ends it.

A campaign's pool workers run trials for minutes and hold a few hundred megabytes each. Python's process
pool shuts them down when the campaign stops in an orderly way (Ctrl-C, SIGTERM), but a campaign killed
with SIGKILL, or dying in a way that skips its clean-up, leaves them orphaned and running. Each worker
therefore calls :func:`die_with_parent` when it starts:

- on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` asks the kernel to kill the worker the moment its parent
  dies (immediate, nothing to poll);
- everywhere, a daemon thread checks once a second whether the parent is still the one it started with
  (an orphan is re-parented, so ``os.getppid()`` changes) and ends the worker with ``os._exit`` if not.

The second covers the one case the first misses (the kernel's signal follows the parent *thread* that
created the worker) and platforms without ``prctl``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

_PR_SET_PDEATHSIG = 1
#: How often the watchdog thread looks at its parent (s).
POLL_PERIOD_S = 1.0


def die_with_parent(parent: int | None = None, poll_period_s: float = POLL_PERIOD_S) -> None:
    """Make this process end when its parent process ``parent`` (default: the current parent) ends. Call it
    first thing in a worker, with the parent's pid taken *in the parent*: a parent that died while the
    worker was still starting is then noticed too."""
    parent = os.getppid() if parent is None else parent
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass   # the watchdog below still covers it
    if os.getppid() != parent:       # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(poll_period_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()
