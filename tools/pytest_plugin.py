"""A pytest plugin for testing missions on the stub vehicle.

Load it with ``-p iauv.tools.pytest_plugin`` (or ``pytest_plugins = ["iauv.tools.pytest_plugin"]`` in a test
module; installed packages register it as the ``iauv`` pytest11 entry point). Fixtures:

- ``iauv_mission(path, **overrides)``: load a mission file (relative to the current directory or to the
  pytest root directory).
- ``iauv_trial(mission, scenario=None, seed=0, perception="model", timeout_s=None, log_path=None, ...)``:
  a :class:`MissionTrial`, the mission ready to run on a fresh stub vehicle; ``trial.inject(...)``
  schedules faults, ``trial.run()`` runs it and returns the :class:`executive.recorder.Trace`.
- ``iauv_replay(log, mission=None)``: replay a recorded log (:func:`executive.replay.replay`).

::

    def test_homing_retries_after_a_blackout(iauv_trial):
        trial = iauv_trial("missions/dock.yaml", seed=1)
        trial.inject("camera_blackout", {"camera": "front"}, when_node_started="Homing", after_s=1.0,
                     duration_s=4.0)
        trace = trial.run()
        assert trace.status == "SUCCESS"
        assert trace.statuses("Homing") == ["RUNNING", "FAILURE", "RUNNING", "SUCCESS"]
        trace.assert_failure("PANEL_LOST")
        assert trial.world["docked"]

``--iauv-coverage`` reports at the end of the session, per mission, which nodes ran and which outcomes
(success, failure, halted) each has shown, over every trial and replay of the session.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from iauv.tools.recorder import Trace
    from iauv.tools.replay import ReplayResult

OUTCOME_WORDS = {"SUCCESS": "success", "FAILURE": "failure", "HALTED": "halted"}


class Coverage:
    """Per mission: every node path of its tree, and the outcomes seen for each."""

    def __init__(self) -> None:
        self.missions: dict[str, dict[str, set[str] | None]] = {}   # None: never ran

    def add(self, mission: str, trace: Trace) -> None:
        nodes = self.missions.setdefault(mission, {})
        for path in trace.paths:
            nodes.setdefault(path, None)
        for path, outcomes in trace.coverage().items():
            seen = nodes.get(path) or set()
            nodes[path] = seen | outcomes

    def lines(self) -> list[str]:
        out = []
        for mission, nodes in sorted(self.missions.items()):
            ran = sum(1 for v in nodes.values() if v is not None)
            out.append(f"mission {mission}: {ran}/{len(nodes)} nodes ran")
            for path, outcomes in nodes.items():
                if outcomes is None:
                    text = "never ran"
                else:
                    shown = [OUTCOME_WORDS[o] for o in ("SUCCESS", "FAILURE", "HALTED") if o in outcomes]
                    text = ", ".join(shown) if shown else "ran, never ended"
                out.append(f"  {path}: {text}")
        return out

    def as_dict(self) -> dict[str, dict[str, list[str] | None]]:
        return {m: {p: (None if o is None else sorted(o)) for p, o in nodes.items()}
                for m, nodes in self.missions.items()}


_COVERAGE = pytest.StashKey[Coverage]()


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("iauv", "iauv missions")
    group.addoption("--iauv-coverage", action="store_true", default=False,
                    help="report, per mission, which nodes ran and which outcomes each node has shown")


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_COVERAGE] = Coverage()
    config.addinivalue_line("markers", "iauv: a test that runs iauv missions")


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    if not config.getoption("iauv_coverage", default=False):
        return
    coverage = config.stash.get(_COVERAGE, None)
    terminalreporter.section("iauv mission coverage")
    if coverage is None or not coverage.missions:
        terminalreporter.write_line("no mission ran")
        return
    for line in coverage.lines():
        terminalreporter.write_line(line)


def coverage_of(config: pytest.Config) -> Coverage:
    """The session's mission coverage (also collected without ``--iauv-coverage``)."""
    return config.stash[_COVERAGE]


# ---------------------------------------------------------------------------------------------------------


def _resolve(path: str | Path, root: Path) -> Path:
    p = Path(path)
    if p.is_absolute() or p.exists():
        return p
    candidate = root / p
    return candidate if candidate.exists() else p


class MissionTrial:
    """One mission on one fresh stub vehicle, with faults, recorded in memory (and to ``log_path``).

    The run generator is ``numpy.random.default_rng([seed, 1])`` and the vehicle ``make_stub_vehicle(seed,
    scenario, perception)``, as for ``iauv run --seed``, so a trial reproduces a command-line run.
    """

    def __init__(self, mission: Any, *, scenario: Any = None, seed: int = 0, perception: str = "model",
                 timeout_s: float | None = None, on_failure: str | None = None,
                 log_path: str | Path | None = None, substitutions: Mapping[str, Any] | None = None,
                 vehicle: Any = None, on_trace: Callable[[Any, Trace], None] | None = None,
                 **vehicle_options: Any) -> None:
        import numpy as np

        from iauv.tools.recorder import RecordedRun
        from iauv.tools.simulated import make_stub_vehicle

        if vehicle is None:
            vehicle = make_stub_vehicle(seed, scenario, perception=perception, **vehicle_options)
        self.vehicle = vehicle
        self.mission = mission
        scenario_path = scenario if isinstance(scenario, (str, Path)) else None
        self.recorded = RecordedRun(mission, vehicle, np.random.default_rng([seed, 1]), seed=seed,
                                    log_path=log_path, scenario_path=scenario_path,
                                    options={"perception": perception}, timeout_s=timeout_s,
                                    on_failure=on_failure, substitutions=substitutions)
        self._on_trace = on_trace
        self.result: Any = None
        self.trace: Trace | None = None

    @property
    def runner(self) -> Any:
        return self.recorded.runner

    def inject(self, kind: str, params: Mapping[str, Any] | None = None, *, at_s: float | None = None,
               when_node_started: str | None = None, after_s: float = 0.0,
               duration_s: float | None = None) -> Any:
        """Schedule a fault (kinds and aliases: :mod:`executive.faults`)."""
        return self.recorded.injector.inject(kind, params, at_s=at_s, when_node_started=when_node_started,
                                             after_s=after_s, duration_s=duration_s)

    def run(self) -> Trace:
        self.result = self.recorded.run()
        self.trace = self.recorded.trace
        if self._on_trace is not None:
            self._on_trace(self.mission, self.trace)
        return self.trace

    @property
    def status(self) -> str:
        return self.result.status

    @property
    def summary(self) -> dict[str, Any]:
        return self.result.summary

    @property
    def world(self) -> dict[str, Any]:
        """The true world at the end of the run (``vehicle.truth()``)."""
        return self.vehicle.truth()

    @property
    def fired(self) -> list[tuple[float, Any]]:
        """The faults the injector fired, with the mission time."""
        return list(self.recorded.injector.fired)


@pytest.fixture
def iauv_mission(request: pytest.FixtureRequest) -> Callable[..., Any]:
    """``iauv_mission("missions/dock.yaml", attempts=2)``: a loaded mission with parameter overrides."""
    from iauv.executive.loader import load_mission

    root = Path(request.config.rootpath)

    def load(path: str | Path, **overrides: Any) -> Any:
        return load_mission(_resolve(path, root), overrides or None)

    return load


@pytest.fixture
def iauv_trial(request: pytest.FixtureRequest,
               iauv_mission: Callable[..., Any]) -> Callable[..., MissionTrial]:
    """``iauv_trial(mission_or_path, scenario=None, seed=0, ...)``: a :class:`MissionTrial`."""
    coverage = request.config.stash.get(_COVERAGE, None)
    root = Path(request.config.rootpath)

    def record(mission: Any, trace: Trace) -> None:
        if coverage is not None:
            coverage.add(mission.name, trace)

    def make(mission: Any, scenario: Any = None, **kwargs: Any) -> MissionTrial:
        if isinstance(mission, (str, Path)):
            mission = iauv_mission(mission)
        if isinstance(scenario, (str, Path)):
            scenario = _resolve(scenario, root)
        return MissionTrial(mission, scenario=scenario, on_trace=record, **kwargs)

    return make


@pytest.fixture
def iauv_replay(request: pytest.FixtureRequest) -> Callable[..., ReplayResult]:
    """``iauv_replay(log_path, mission=None, substitutions=None)``: replay a log; ``.identical``,
    ``.divergence``, ``.differences``, ``.trace``."""
    from iauv.tools.replay import replay

    coverage = request.config.stash.get(_COVERAGE, None)
    root = Path(request.config.rootpath)

    def run(log: Any, mission: Any = None, substitutions: Mapping[str, Any] | None = None) -> ReplayResult:
        if isinstance(log, (str, Path)):
            log = _resolve(log, root)
        if isinstance(mission, (str, Path)):
            mission = _resolve(mission, root)
        result = replay(log, mission, substitutions)
        if coverage is not None:
            name = result.log.metadata.get("mission_name", "?")
            coverage.add(str(name), result.trace)
        return result

    return run
