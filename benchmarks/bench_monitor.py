"""Monitor benchmark: what watching a run in the monitor page costs.

``monitor_overhead_ratio`` = wall time of a run of the bundled TRITON mission (``missions/triton.yaml``,
the paper's two-phase intervention) on the stub vehicle (modelled perception, seed 1, unpaced) with the
live monitor attached (observer, run gate, server) and one page connected / wall time of the same run
unwatched. Target: at most 1.10. The page is the monitor page in a real headless
Chromium (the system's, driven by Playwright) when one is installed, so the browser's own work on the
machine's cores counts too; without one, a client thread reading the event stream stands in for it (the
server's side of the work is the same), and a line on stderr says so.

``monitor_idle_overhead_ratio``: the same with the monitor attached and no page connected (the observer
then returns at once; target: 1.00 within the measurement's noise).

``monitor_cpu_overhead_ratio``: the CPU time the watched run costs (this process, all its threads, plus
the browser's processes during the run) / the CPU time of the unwatched run. Unlike wall time it does not
depend on how busy the rest of the machine is, so it shows the work the monitor adds where wall-time
ratios on a loaded machine are mostly noise.

Runs alternate, five of each after one of each to warm up, and the fastest of each kind is kept; the
clock starts once the page has drawn the tree and its first frame.
"""

from __future__ import annotations

import os
import shutil
import sys
import threading
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

from iauv.executive.loader import load_mission
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.monitor.live import LiveMonitor, RunControl
from iauv.tools.monitor.server import MonitorServer

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "triton.yaml"
SEED = 1
REPEATS = 5


def _runner(mission):
    run = assemble(RunSpec(mission, seed=SEED, perception="model"))
    return run.runner, run.vehicle


def _children_cpu_s() -> dict[int, float]:
    """CPU time (s) so far of each of this process's descendants (the browser and its driver), from /proc."""
    parents: dict[int, int] = {}
    cpu: dict[int, float] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii", errors="replace") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(entry)] = int(fields[1])
        cpu[int(entry)] = (int(fields[11]) + int(fields[12])) / tick
    mine, out = {os.getpid()}, {}
    grew = True
    while grew:
        grew = False
        for pid, parent in parents.items():
            if parent in mine and pid not in mine:
                mine.add(pid)
                out[pid] = cpu[pid]
                grew = True
    return out


def _children_spent_s(before: dict[int, float]) -> float:
    """CPU time the descendants spent since ``before`` (a process that has ended since is left out)."""
    if not os.path.isdir("/proc"):
        return 0.0
    return sum(max(0.0, t - before.get(pid, 0.0)) for pid, t in _children_cpu_s().items())


def _plain(mission) -> tuple[float, float]:
    runner, _ = _runner(mission)
    cpu0, start = time.process_time(), time.perf_counter()
    runner.run()
    return time.perf_counter() - start, time.process_time() - cpu0


def _plain_s(mission) -> float:
    return _plain(mission)[0]


@contextmanager
def _page():
    """A function that connects a page to a monitor URL (Chromium if installed, else a stream reader)."""
    chromium = shutil.which("chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if chromium is None or sync_playwright is None:
        print("monitor_overhead_ratio: no Chromium/playwright; an event-stream reader stands in for the page",
              file=sys.stderr)

        def connect(url: str):
            def read() -> None:
                with urllib.request.urlopen(url + "events", timeout=120) as stream:
                    for _ in stream:
                        pass
            thread = threading.Thread(target=read, daemon=True)
            thread.start()
            return thread.join
        yield connect
        return
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True,
                                    args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])

        def connect(url: str):
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(url)
            page.wait_for_selector("body[data-ready=true]")
            page.wait_for_timeout(500)          # the first frame drawn: the clock times the run only
            return page.close
        try:
            yield connect
        finally:
            browser.close()


def _watched(mission, connect=None) -> tuple[float, float]:
    runner, vehicle = _runner(mission)
    control = RunControl()
    live = LiveMonitor(runner, vehicle, control)
    runner.add_observer(live)
    runner.set_gate(control)
    server = MonitorServer(live, port=0)
    done = None
    try:
        if connect is not None:
            done = connect(server.url)
            while not live.hub.clients:
                time.sleep(0.01)
        children = _children_cpu_s() if os.path.isdir("/proc") else {}
        cpu0, start = time.process_time(), time.perf_counter()
        result = runner.run()
        elapsed = time.perf_counter() - start
        cpu = time.process_time() - cpu0 + _children_spent_s(children)
        live.finish(result)
    finally:
        server.close()
        if done is not None:
            done()
    return elapsed, cpu


def _watched_s(mission, connect=None) -> float:
    return _watched(mission, connect)[0]


def monitor_overhead_ratio() -> float:
    mission = load_mission(MISSION)
    with _page() as connect:
        _plain_s(mission), _watched_s(mission, connect)
        plain, watched = [], []
        for _ in range(REPEATS):
            plain.append(_plain_s(mission))
            watched.append(_watched_s(mission, connect))
    return min(watched) / min(plain)


def monitor_idle_overhead_ratio() -> float:
    mission = load_mission(MISSION)
    _plain_s(mission), _watched_s(mission)
    plain, watched = [], []
    for _ in range(REPEATS):
        plain.append(_plain_s(mission))
        watched.append(_watched_s(mission))
    return min(watched) / min(plain)


def monitor_cpu_overhead_ratio() -> float:
    mission = load_mission(MISSION)
    with _page() as connect:
        _plain(mission), _watched(mission, connect)
        plain, watched = [], []
        for _ in range(REPEATS):
            plain.append(_plain(mission)[1])
            watched.append(_watched(mission, connect)[1])
    return min(watched) / min(plain)


METRICS = {"monitor_overhead_ratio": monitor_overhead_ratio,
           "monitor_cpu_overhead_ratio": monitor_cpu_overhead_ratio,
           "monitor_idle_overhead_ratio": monitor_idle_overhead_ratio}
