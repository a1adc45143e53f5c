"""The mission runner: ticking on the simulated clock, mission timeout, watchdogs, safe stop, observers,
isolation of two runs, and the run summary."""

from __future__ import annotations

import numpy as np
import pytest
from py_trees.blackboard import Blackboard
from py_trees.common import Access

from iauv.executive.loader import parse_mission
from iauv.executive.runner import MissionRunner
from iauv.vehicles.hal import ArmState, Event, MotionRequest, NavigationEstimate, RequestKind, VehicleEvent


class FakeClock:
    def __init__(self) -> None:
        self.t_s = 0.0

    def now_s(self) -> float:
        return self.t_s


class FakeNavigation:
    def __init__(self, vehicle: FakeVehicle) -> None:
        self.vehicle = vehicle

    def estimate(self) -> NavigationEstimate:
        v = self.vehicle
        stamp = v.clock.t_s if v.nav_frozen_at_s is None else v.nav_frozen_at_s
        return NavigationEstimate(
            t_s=stamp,
            position_m=np.array([0.0, 0.0, v.depth_m]),
            rpy_rad=np.zeros(3),
            velocity_mps=np.zeros(3),
            angular_velocity_radps=np.zeros(3),
            position_covariance=np.eye(3) * 0.01,
            velocity_covariance=np.eye(3) * 1e-4,
        )


class FakePerception:
    def __init__(self) -> None:
        self.detections = {}

    def latest(self, kind):
        return self.detections.get(kind)

    def enable(self, kind, enabled):
        pass


class FakeMotion:
    def __init__(self) -> None:
        self.requests: list[MotionRequest] = []

    def request(self, request: MotionRequest) -> None:
        self.requests.append(request)

    def cancel(self, requester: str) -> None:
        self.requests = [r for r in self.requests if r.requester != requester]

    def active_requests(self) -> list[MotionRequest]:
        return list(self.requests)


class FakeArm:
    def state(self) -> ArmState:
        return ArmState(
            t_s=0.0,
            joint_positions_rad=np.zeros(4),
            hall_positions_rad=np.zeros(4),
            initialised=False,
            jaw_closed=False,
            at_limits=(False,) * 4,
        )

    def request_joint_velocities(self, qdot_radps, requester):
        pass

    def set_jaw(self, closed):
        pass

    def set_zero(self):
        pass


class FakeVehicle:
    """A test double of the hardware boundary: a clock that advances, a fixed navigation estimate."""

    def __init__(self, depth_m: float = 5.0) -> None:
        self.clock = FakeClock()
        self.navigation = FakeNavigation(self)
        self.perception = FakePerception()
        self.motion = FakeMotion()
        self.arm = FakeArm()
        self.depth_m = depth_m
        self.nav_frozen_at_s: float | None = None
        self.pending_events: list[Event] = []
        self.scheduled: list[tuple[float, str, object]] = []  # (t_s, attribute, value) changes
        self.is_docked = False
        self.safe_stops = 0
        self.surfaces = 0
        self.advanced_s = 0.0

    def events(self) -> list[Event]:
        out, self.pending_events = self.pending_events, []
        return out

    def docked(self) -> bool:
        return self.is_docked

    def advance(self, dt_s: float) -> None:
        self.clock.t_s += dt_s
        self.advanced_s += dt_s
        for item in [s for s in self.scheduled if s[0] <= self.clock.t_s + 1e-9]:
            self.scheduled.remove(item)
            if item[1] == "event":
                self.pending_events.append(Event(VehicleEvent.FAULT, self.clock.t_s, str(item[2])))
            else:
                setattr(self, item[1], item[2])

    def truth(self) -> dict:
        return {"docked": self.is_docked, "depth_m": self.depth_m}

    def safe_stop(self) -> None:
        self.safe_stops += 1
        self.motion.requests.clear()

    def surface(self) -> None:
        self.surfaces += 1


def run(text: str, vehicle: FakeVehicle | None = None, **kwargs):
    vehicle = vehicle or FakeVehicle()
    mission = parse_mission(text, "m.yaml")
    runner = MissionRunner(mission, vehicle, np.random.default_rng(0), seed=7, simulation=vehicle, **kwargs)
    return runner, runner.run(), vehicle


def test_runner_advances_the_simulated_clock_one_tick_period_between_ticks():
    runner, result, vehicle = run("mission: m\ntree: {wait: {duration_s: 2.0}}\n", tick_rate_hz=10)
    assert result.status == "SUCCESS"
    assert result.summary["ticks"] == 21  # t = 0.0, 0.1, ..., 2.0
    assert result.summary["sim_time_s"] == pytest.approx(2.0)
    assert vehicle.advanced_s == pytest.approx(2.0)


def test_mission_timeout_stops_the_vehicle_and_records_the_reason():
    vehicle = FakeVehicle()
    vehicle.motion.request(
        MotionRequest(kind=RequestKind.TWIST, values=(0.0,) * 6, disable_axis=(False,) * 6, requester="test")
    )
    runner, result, vehicle = run("mission: m\ntree: {idle: }\n", vehicle, timeout_s=3.0)
    assert result.status == "FAILURE"
    assert [f["reason"] for f in result.summary["failures"]] == ["MISSION_TIMEOUT"]
    assert result.summary["sim_time_s"] == pytest.approx(3.0)
    assert vehicle.safe_stops == 1 and vehicle.motion.active_requests() == []
    assert vehicle.surfaces == 0
    assert runner.root.status.name == "INVALID"  # the tree was halted


def test_failure_with_on_failure_surface_asks_for_an_ascent_after_the_safe_stop():
    _, result, vehicle = run("mission: m\ntree: {fail: {reason: NOT_SEATED}}\n", on_failure="surface")
    assert result.status == "FAILURE"
    assert vehicle.safe_stops == 1 and vehicle.surfaces == 1


def test_success_stops_the_vehicle_but_does_not_surface():
    _, result, vehicle = run("mission: m\ntree: {succeed: }\n", on_failure="surface")
    assert result.status == "SUCCESS" and vehicle.safe_stops == 1 and vehicle.surfaces == 0


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (("depth_m", 21.0), "DEPTH_LIMIT"),
        (("nav_frozen_at_s", 0.5), "NAV_STALE"),
        (("event", "thruster 2 lost"), "THRUSTER_FAULT"),
    ],
)
def test_watchdogs_abort_the_mission_with_their_reason(change, reason):
    vehicle = FakeVehicle()
    vehicle.scheduled.append((1.0, *change))
    _, result, vehicle = run("mission: m\ntree: {idle: }\n", vehicle, timeout_s=60)
    assert result.status == "FAILURE"
    assert result.summary["failures"][-1]["reason"] == reason
    assert result.summary["sim_time_s"] < 3.0
    assert vehicle.safe_stops == 1


def test_phases_appear_in_the_timeline_with_status_and_times():
    text = (
        "mission: m\ntree:\n  sequence:\n    - phase: Approach\n      wait: {duration_s: 1}\n"
        "    - phase: Homing\n      timeout: {timeout_s: 2, child: {idle: }}\n"
    )
    _, result, _ = run(text)
    phases = result.summary["phases"]
    assert [(p["name"], p["status"]) for p in phases] == [("Approach", "SUCCESS"), ("Homing", "FAILURE")]
    assert phases[0]["start_s"] == pytest.approx(0.0) and phases[0]["end_s"] == pytest.approx(1.0)
    assert phases[1]["end_s"] == pytest.approx(3.0)
    assert result.summary["failures"][0]["reason"] == "TIMEOUT"


def test_a_phase_halted_by_the_mission_timeout_is_marked_halted():
    _, result, _ = run("mission: m\ntree: {phase: Pushing, idle: }\n", timeout_s=1.0)
    assert result.summary["phases"] == [
        {"name": "Pushing", "status": "HALTED", "start_s": 0.0, "end_s": pytest.approx(1.0)}
    ]


def test_cleanup_of_a_halted_try_is_finished_before_the_vehicle_is_stopped():
    text = (
        "mission: m\ntree:\n  try:\n    body: {idle: }\n    cleanup:\n      sequence:\n"
        "        - wait: {duration_s: 2}\n        - set_blackboard: {key: backed_off, value: true}\n"
    )
    seen = []
    vehicle = FakeVehicle()
    mission = parse_mission(text, "m.yaml")
    runner = MissionRunner(mission, vehicle, np.random.default_rng(0), simulation=vehicle, timeout_s=1.0)
    cleanup = runner.root.children[1]
    runner.add_observer(lambda tick: seen.append(tick.t_s))
    result = runner.run()
    assert result.status == "FAILURE"
    assert cleanup.status.name == "SUCCESS"  # the back-off ran to completion after the halt
    assert vehicle.clock.t_s == pytest.approx(3.0)  # 1 s of mission + 2 s of cleanup
    assert vehicle.safe_stops == 1
    assert len(seen) == 10  # observers see the tree's ticks


def test_observers_are_called_after_every_tick_with_time_and_phase():
    seen = []
    vehicle = FakeVehicle()
    mission = parse_mission("mission: m\ntree: {phase: Waiting, wait: {duration_s: 0.5}}\n", "m.yaml")
    runner = MissionRunner(mission, vehicle, np.random.default_rng(0), simulation=vehicle)
    runner.add_observer(lambda tick: seen.append((tick.tick, round(tick.t_s, 6), tick.phase)))
    runner.run()
    assert seen[0] == (1, 0.0, "Waiting")
    assert seen[-1] == (6, 0.5, None)


BLACKBOARD_MISSION = """
mission: counter
parameters:
  value: {type: int, default: 1}
tree:
  sequence:
    - condition: {key: blackboard.mark, op: missing}
    - set_blackboard: {key: mark, value: $value}
    - condition: {key: blackboard.mark, op: "==", value: $value}
"""


def test_two_runs_in_one_process_do_not_share_blackboard_state():
    m1 = parse_mission(BLACKBOARD_MISSION, "m.yaml", overrides={"value": 1})
    m2 = parse_mission(BLACKBOARD_MISSION, "m.yaml", overrides={"value": 2})
    v1, v2 = FakeVehicle(), FakeVehicle()
    r1 = MissionRunner(m1, v1, np.random.default_rng(1), simulation=v1)
    r2 = MissionRunner(m2, v2, np.random.default_rng(2), simulation=v2)
    r1.root.tick_once()  # run 1 has written its mark...
    assert r1.root.status.name == "SUCCESS"
    assert r2.run().succeeded  # ...which run 2 does not see
    board = r1.context.blackboard_client("check")
    board.register_key(key="mark", access=Access.READ)
    assert board.get("mark") == 1  # and run 2 did not overwrite it
    assert not any(k.startswith(r2.context.namespace + "/") for k in Blackboard.storage)  # run 2 cleared up


def test_summary_has_the_documented_keys_and_world_truth():
    _, result, _ = run("mission: m\ntree: {succeed: }\n")
    assert set(result.summary) == {
        "mission",
        "status",
        "seed",
        "sim_time_s",
        "wall_time_s",
        "ticks",
        "phases",
        "dockings",
        "failures",
        "world",
    }
    assert result.summary["seed"] == 7
    assert result.summary["world"] == {"docked": False, "depth_m": 5.0}


def test_a_failing_tree_without_a_recorded_reason_gets_one():
    _, result, _ = run("mission: m\ntree: {inverter: {child: {succeed: }}}\n")
    assert result.summary["failures"][0]["reason"] == "FAILED"


def test_progress_lines_are_few_per_ten_simulated_seconds():
    lines = []
    _, result, _ = run(
        "mission: m\ntree:\n  repeat:\n    times: forever\n    child: {phase: Blink, "
        "wait: {duration_s: 0.2}}\n",
        timeout_s=60,
        progress=lines.append,
    )
    assert result.summary["failures"][0]["reason"] == "MISSION_TIMEOUT"
    assert 6 <= len(lines) <= 6 * 4 + 1  # 6 windows of 10 s, at most 4 lines each, plus the result
    assert lines[-1].endswith("FAILURE (MISSION_TIMEOUT: mission still running after 60 s)")


def test_a_runner_runs_only_once():
    runner, _, _ = run("mission: m\ntree: {succeed: }\n")
    with pytest.raises(RuntimeError):
        runner.run()


def test_wall_clock_mode_paces_ticks_and_still_advances_a_simulated_vehicle():
    _, result, vehicle = run("mission: m\ntree: {wait: {duration_s: 0.05}}\n", tick_rate_hz=200, clock="wall")
    assert result.status == "SUCCESS"
    assert result.summary["ticks"] == 11
    assert vehicle.advanced_s == pytest.approx(0.05)


def test_substitutions_replace_a_behaviour_by_a_test_double_without_editing_the_mission():
    from iauv.behaviours.common import Fail

    mission = parse_mission(
        "mission: m\ntree: {sequence: [{succeed: }, {wait: {duration_s: 100}}]}\n", "m.yaml"
    )
    double = {"wait": lambda name, params, ctx: Fail(name, Fail.Params(reason="DOUBLE"), ctx)}
    vehicle = FakeVehicle()
    result = MissionRunner(mission, vehicle, np.random.default_rng(0), simulation=vehicle,
                           substitutions=double).run()
    assert result.summary["failures"][0]["reason"] == "DOUBLE"
    assert result.summary["ticks"] == 1


def test_after_a_watchdog_abort_pending_cleanups_are_dropped_and_the_vehicle_stopped_at_once():
    text = (
        "mission: m\ntree:\n  try:\n    body: {idle: }\n    cleanup:\n      sequence:\n"
        "        - wait: {duration_s: 5}\n        - set_blackboard: {key: backed_off, value: true}\n"
    )
    vehicle = FakeVehicle()
    vehicle.scheduled.append((1.0, "depth_m", 30.0))
    runner, result, vehicle = run(text, vehicle)
    assert result.summary["failures"][-1]["reason"] == "DEPTH_LIMIT"
    assert runner.root.children[1].status.name == "INVALID"  # the cleanup did not run to its end
    assert vehicle.clock.t_s == pytest.approx(1.0) and vehicle.safe_stops == 1
