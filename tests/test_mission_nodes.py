"""Semantics of every construct of the mission language, as small truth tables (child status -> node
status), ticked on a simulated clock."""

from __future__ import annotations

import numpy as np
import pytest
from py_trees.common import Access, Status
from test_runner import FakeVehicle

from iauv.behaviours.base import MissionContext
from iauv.behaviours.record import RunReport
from iauv.executive.builder import build_tree
from iauv.executive.loader import parse_mission

S, F, R = Status.SUCCESS, Status.FAILURE, Status.RUNNING
LEAF = {S: "{succeed: }", F: "{fail: {reason: BROKEN}}", R: "{idle: }"}


class Harness:
    """A tree built from a flow-style YAML node, ticked at 10 Hz on a fake vehicle's clock."""

    def __init__(self, node: str, vehicle: FakeVehicle | None = None) -> None:
        self.vehicle = vehicle or FakeVehicle()
        self.report = RunReport()
        self.context = MissionContext(vehicle=self.vehicle, rng=np.random.default_rng(0), report=self.report)
        self.built = build_tree(parse_mission(f"mission: t\ntree: {node}\n", "t.yaml"), self.context)
        self.root = self.built.root
        self.board = self.context.blackboard_client("test")

    def set(self, key: str, value) -> None:
        self.board.register_key(key=key, access=Access.WRITE)
        self.board.set(key, value)

    def get(self, key: str):
        self.board.register_key(key=key, access=Access.READ)
        return self.board.get(key)

    def tick(self, n: int = 1) -> Status:
        for _ in range(n):
            self.root.tick_once()
            self.vehicle.advance(0.1)
        return self.root.status

    def reasons(self) -> list[str]:
        return [f.reason for f in self.report.failures]


@pytest.mark.parametrize("kind", ["sequence", "reactive_sequence"])
@pytest.mark.parametrize(
    ("first", "second", "expected"),
    [
        (S, S, S),
        (S, F, F),
        (S, R, R),
        (F, S, F),
        (F, R, F),
        (R, S, R),
    ],
)
def test_sequence_returns_first_non_success_child_status(kind, first, second, expected):
    h = Harness(f"{{{kind}: [{LEAF[first]}, {LEAF[second]}]}}")
    assert h.tick() == expected


@pytest.mark.parametrize("kind", ["selector", "reactive_selector"])
@pytest.mark.parametrize(
    ("first", "second", "expected"),
    [
        (F, F, F),
        (F, S, S),
        (F, R, R),
        (S, F, S),
        (S, R, S),
        (R, F, R),
    ],
)
def test_selector_returns_first_non_failure_child_status(kind, first, second, expected):
    h = Harness(f"{{{kind}: [{LEAF[first]}, {LEAF[second]}]}}")
    assert h.tick() == expected


@pytest.mark.parametrize(("kind", "expected_after_change"), [("sequence", R), ("reactive_sequence", F)])
def test_reactive_sequence_rechecks_earlier_children_and_memory_sequence_does_not(
    kind, expected_after_change
):
    h = Harness(f"{{{kind}: [{{condition: {{key: blackboard.go, op: '==', value: true}}}}, {{idle: }}]}}")
    h.set("go", True)
    assert h.tick() == R
    h.set("go", False)
    assert h.tick() == expected_after_change


@pytest.mark.parametrize(("kind", "expected_after_change"), [("selector", R), ("reactive_selector", S)])
def test_reactive_selector_returns_to_higher_priority_and_memory_selector_does_not(
    kind, expected_after_change
):
    h = Harness(f"{{{kind}: [{{condition: {{key: blackboard.go, op: '==', value: true}}}}, {{idle: }}]}}")
    h.set("go", False)
    assert h.tick() == R
    h.set("go", True)
    assert h.tick() == expected_after_change
    if kind == "reactive_selector":
        assert h.root.children[1].status == Status.INVALID  # the lower-priority branch was halted


@pytest.mark.parametrize(
    ("success", "first", "second", "expected"),
    [
        ("all", S, S, S),
        ("all", S, R, R),
        ("all", F, R, F),
        ("all", R, R, R),
        ("one", S, R, S),
        ("one", R, R, R),
        ("one", F, R, F),
        ("one", S, S, S),
    ],
)
def test_parallel_success_policy_all_or_one(success, first, second, expected):
    h = Harness(f"{{parallel: {{success: {success}, children: [{LEAF[first]}, {LEAF[second]}]}}}}")
    assert h.tick() == expected
    if expected != R:
        assert all(c.status != R for c in h.root.children)  # nothing is left running


@pytest.mark.parametrize(
    ("attempts", "needed", "expected", "ticks"), [(3, 3, S, 3), (2, 3, F, 2), (1, 1, S, 1)]
)
def test_retry_tries_again_until_attempts_are_used_and_exposes_the_attempt(attempts, needed, expected, ticks):
    child = f"{{sequence: [{{condition: {{key: blackboard.n, op: '>=', value: {needed}}}}}, {{succeed: }}]}}"
    h = Harness(f"{{retry: {{attempts: {attempts}, attempt_key: n, child: {child}}}}}")
    statuses = [h.tick() for _ in range(ticks)]
    assert statuses[:-1] == [R] * (ticks - 1)
    assert statuses[-1] == expected
    assert h.get("n") == min(needed, attempts)
    assert h.root.attempt == min(needed, attempts)


def test_retry_passes_a_running_child_through():
    h = Harness("{retry: {attempts: 2, child: {idle: }}}")
    assert h.tick(5) == R


def test_timeout_fails_with_reason_timeout_on_the_simulated_clock_and_halts_the_child():
    h = Harness("{timeout: {timeout_s: 1.0, child: {idle: }}}")
    assert h.tick(10) == R  # ticked at t = 0.0 .. 0.9
    assert h.tick() == F  # t = 1.0: deadline reached
    assert h.root.children[0].status == Status.INVALID
    assert h.reasons() == ["TIMEOUT"]
    assert h.report.failures[0].t_s == pytest.approx(1.0)


@pytest.mark.parametrize(("child", "expected"), [(S, S), (F, F)])
def test_timeout_returns_the_child_result_before_the_deadline(child, expected):
    h = Harness(f"{{timeout: {{timeout_s: 1.0, child: {LEAF[child]}}}}}")
    assert h.tick() == expected
    assert "TIMEOUT" not in h.reasons()


def test_guard_halts_its_child_and_fails_with_its_reason_when_the_condition_turns_false():
    vehicle = FakeVehicle(depth_m=5.0)
    h = Harness(
        "{guard: {condition: {key: nav.depth_m, op: '<', value: 20}, reason: TOO_DEEP, "
        "message: below the depth limit, child: {idle: }}}",
        vehicle,
    )
    assert h.tick(3) == R
    vehicle.depth_m = 25.0
    assert h.tick() == F
    assert h.root.children[0].status == Status.INVALID
    assert h.report.failures[-1].reason == "TOO_DEEP"
    assert h.report.failures[-1].message == "below the depth limit"


@pytest.mark.parametrize(
    ("holds", "child", "expected"), [(True, S, S), (True, F, F), (True, R, R), (False, S, F), (False, R, F)]
)
def test_guard_truth_table(holds, child, expected):
    vehicle = FakeVehicle()
    vehicle.is_docked = holds
    h = Harness(
        f"{{guard: {{condition: {{key: vehicle.docked, op: '==', value: true}}, child: {LEAF[child]}}}}}",
        vehicle,
    )
    assert h.tick() == expected
    if not holds:
        assert h.reasons() == ["GUARD_FAILED"]


@pytest.mark.parametrize(
    ("kind", "child", "expected"),
    [
        ("inverter", S, F),
        ("inverter", F, S),
        ("inverter", R, R),
        ("force_success", S, S),
        ("force_success", F, S),
        ("force_success", R, R),
        ("force_failure", S, F),
        ("force_failure", F, F),
        ("force_failure", R, R),
    ],
)
def test_status_decorators_truth_table(kind, child, expected):
    h = Harness(f"{{{kind}: {{child: {LEAF[child]}}}}}")
    assert h.tick() == expected


def test_repeat_n_times_succeeds_after_n_child_successes():
    h = Harness("{repeat: {times: 3, child: {succeed: }}}")
    assert [h.tick() for _ in range(3)] == [R, R, S]


def test_repeat_fails_as_soon_as_the_child_fails():
    h = Harness("{repeat: {times: 3, child: {fail: }}}")
    assert h.tick() == F


def test_repeat_forever_never_finishes_on_success():
    h = Harness("{repeat: {times: forever, child: {succeed: }}}")
    assert h.tick(50) == R


def test_once_runs_its_child_once_and_then_returns_the_remembered_result():
    h = Harness("{once: {child: {fail: {reason: ONCE_ONLY}}}}")
    assert h.tick() == F
    assert h.tick(3) == F
    assert h.reasons() == ["ONCE_ONLY"]  # the child was not ticked again


def test_try_runs_cleanup_to_completion_after_body_failure_and_returns_failure():
    h = Harness(
        "{try: {body: {fail: {reason: NOT_SEATED}}, cleanup: {sequence: ["
        "{set_blackboard: {key: cleaned, value: true}}, {wait: {duration_s: 0.3}}]}}}"
    )
    assert h.tick() == R  # body failed; cleanup started
    assert h.get("cleaned") is True
    assert h.tick(2) == R
    assert h.tick() == F  # cleanup done: the body's result
    assert h.reasons() == ["NOT_SEATED"]


def test_try_returns_success_without_cleanup_when_the_body_succeeds():
    h = Harness("{try: {body: {succeed: }, cleanup: {set_blackboard: {key: cleaned, value: true}}}}")
    assert h.tick() == S
    h.board.register_key(key="cleaned", access=Access.READ)
    assert not h.board.exists("cleaned")


def test_try_hands_its_cleanup_to_the_run_when_halted():
    h = Harness("{try: {body: {idle: }, cleanup: {set_blackboard: {key: cleaned, value: true}}}}")
    assert h.tick() == R
    h.root.stop(Status.INVALID)
    assert h.context.cleanups == [h.root.children[1]]
    h.context.cleanups[0].tick_once()
    assert h.get("cleaned") is True


def test_selector_child_with_on_failure_runs_only_after_a_failure_with_that_reason():
    h = Harness(
        "{selector: [{fail: {reason: TIMEOUT}}, "
        "{on_failure: PANEL_LOST, set_blackboard: {key: branch, value: lost}}, "
        "{on_failure: [TIMEOUT, NOT_SEATED], set_blackboard: {key: branch, value: timeout}}]}"
    )
    assert h.tick() == S
    assert h.get("branch") == "timeout"


def test_on_failure_branch_is_skipped_when_no_failure_was_recorded_in_the_selector():
    h = Harness("{selector: [{inverter: {child: {succeed: }}}, {on_failure: PANEL_LOST, succeed: }]}")
    assert h.tick() == F


@pytest.mark.parametrize(
    ("condition", "expected"),
    [
        ("{key: blackboard.absent, op: missing}", S),
        ("{key: blackboard.absent, op: exists}", F),
        ("{key: blackboard.absent, op: '==', value: 1}", F),
        ("{key: detection.panel.age_s, op: '>', value: 1000}", S),
        ("{key: failure.count, op: '==', value: 0}", S),
        ("{key: failure.last_reason, op: '==', value: ''}", S),
        ("{key: mission.time_s, op: '<', value: 0.05}", S),
        ("{all: [{key: vehicle.docked, op: '==', value: false}, {key: nav.age_s, op: '<', value: 2}]}", S),
        ("{any: [{key: vehicle.docked, op: '==', value: true}, {key: nav.z_m, op: '>', value: 100}]}", F),
        ("{not: {key: arm.initialised, op: '==', value: true}}", S),
    ],
)
def test_condition_reads_vehicle_report_and_blackboard_keys(condition, expected):
    h = Harness(f"{{condition: {condition}}}")
    assert h.tick() == expected


def test_condition_on_last_failure_reason_branches_on_the_reason():
    h = Harness(
        "{sequence: [{force_success: {child: {fail: {reason: PANEL_LOST}}}}, "
        "{condition: {key: failure.last_reason, op: '==', value: PANEL_LOST}}]}"
    )
    assert h.tick() == S


def test_behaviour_attempt_reports_the_enclosing_retry_attempt():
    h = Harness("{retry: {attempts: 3, child: {fail: }}}")
    leaf = h.root.children[0]
    assert leaf.attempt() == 1
    h.tick()
    assert leaf.attempt() == 2
    assert h.tick(2) == F
    assert leaf.attempt() == 3
