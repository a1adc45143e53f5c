"""Homing on a vehicle's clock: the behaviour tree's ticks are stamped a few milliseconds off the 10 Hz
grid, as a vehicle's wall clock (or ROS time) stamps them, and homing must still finish. Its averaging
window used to be judged by the time between its oldest and newest sample, which on such a clock stays just
under the window's length, so homing ran into its timeout."""

from __future__ import annotations

from typing import Any

from iauv.executive.loader import load_mission
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.simulated import make_stub_vehicle

JITTER_S = (0.0, 0.003, 0.001, 0.004, 0.002, 0.0035, 0.0015)   # how late each reading is, in turn (s)


class _LateClock:
    """The stub's clock read a few milliseconds late, by an amount that changes from one physics step to the
    next (at most 4 ms of a 50 ms step, so it never runs backwards). Seven amounts in turn: two samples a
    2 s window apart (40 steps) are never late by the same amount."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def now_s(self) -> float:
        t = self._inner.now_s()
        return t + JITTER_S[round(t * 20.0) % len(JITTER_S)]


class _VehicleOnItsClock:
    """The stub vehicle whose behaviour side reads the late clock; everything else is the stub's."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self.clock = _LateClock(inner.clock)

    def now_s(self) -> float:
        return self.clock.now_s()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def test_homing_finishes_when_ticks_are_stamped_off_the_grid():
    run = assemble(RunSpec(load_mission("missions/dock.yaml"), seed=3, perception="model"),
                   vehicle_factory=lambda *a, **k: _VehicleOnItsClock(make_stub_vehicle(*a, **k)))
    result = run.runner.run()
    assert result.succeeded, result.summary.get("failures")
    phases = [(p["name"], p["status"]) for p in result.summary["phases"]]
    assert phases == [("Mapping", "SUCCESS"), ("Approach", "SUCCESS"), ("Homing", "SUCCESS"),
                      ("Push", "SUCCESS")], phases      # homed at the first attempt
