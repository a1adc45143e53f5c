"""Executive benchmark: what the mission language costs per tick over plain py-trees.

``tick_overhead_ratio`` = (time per tick of the tree built from a mission file) / (time per tick of the same
tree built by hand from py-trees' own classes, with the same behaviour classes and parameters). Target:
at most 1.10.

The hand-built tree uses py-trees' ``Retry``, ``Timeout``, ``EternalGuard``, ``Inverter``... and the usual
idioms where py-trees has no such node (try/cleanup as ``Selector[body, Sequence[cleanup, Failure]]``, an
``on_failure`` gate as ``Sequence[check, child]``). Only ``root.tick_once()`` is timed, not the vehicle.

The mission is ``missions/dock.yaml`` on the stub vehicle when both exist, else the test mission
``tests/data/missions/intervention.yaml`` (docking, valve and redocking stand-ins built from the generic
behaviours: retry, try/cleanup, guard, timeout, conditions, subtrees) on a minimal vehicle double.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import OneShotPolicy, ParallelPolicy, Status

from iauv.behaviours.base import MissionContext
from iauv.executive import registry
from iauv.executive.builder import build_tree
from iauv.executive.conditions import StateReader
from iauv.executive.loader import load_mission
from iauv.executive.model import NodeSpec
from iauv.executive.report import RunReport
from iauv.vehicles.hal import ArmState, NavigationEstimate

ROOT = Path(__file__).resolve().parent.parent
TEST_MISSION = ROOT / "tests" / "data" / "missions" / "intervention.yaml"
TICKS = 3000
DT_S = 0.1


class _Clock:
    def __init__(self) -> None:
        self.t_s = 0.0

    def now_s(self) -> float:
        return self.t_s


class _Vehicle:
    """A minimal vehicle double: a clock, a fixed navigation estimate, nothing detected."""

    def __init__(self) -> None:
        self.clock = _Clock()
        self.navigation = self
        self.perception = self
        self.motion = self
        self.arm = self

    def estimate(self) -> NavigationEstimate:
        return NavigationEstimate(
            t_s=self.clock.t_s,
            position_m=np.array([0.0, 0.0, 5.0]),
            rpy_rad=np.zeros(3),
            velocity_mps=np.zeros(3),
            angular_velocity_radps=np.zeros(3),
            position_covariance=np.eye(3),
            velocity_covariance=np.eye(3),
        )

    def latest(self, kind):
        return None

    def enable(self, kind, enabled):
        pass

    def request(self, request):
        pass

    def cancel(self, requester):
        pass

    def active_requests(self):
        return []

    def state(self) -> ArmState:
        return ArmState(0.0, np.zeros(4), np.zeros(4), False, False, (False,) * 4)

    def events(self):
        return []

    def docked(self) -> bool:
        return False

    def safe_stop(self) -> None:
        pass

    def advance(self, dt_s: float) -> None:
        self.clock.t_s += dt_s


class _Check(Behaviour):
    def __init__(self, name: str, check) -> None:
        super().__init__(name=name)
        self.check = check

    def update(self) -> Status:
        return Status.SUCCESS if self.check() else Status.FAILURE


def hand_built(spec: NodeSpec, ctx: MissionContext) -> Behaviour:
    """The same tree from py-trees' own classes (what a programmer would write without the mission file)."""
    kids = [hand_built(c, ctx) for c in spec.children]
    kind = spec.kind
    if spec.behaviour is not None:
        node = registry.behaviours()[spec.behaviour](spec.name, spec.params, ctx)
    elif kind in ("sequence", "reactive_sequence"):
        node = py_trees.composites.Sequence(spec.name, memory=kind == "sequence", children=kids)
    elif kind in ("selector", "reactive_selector"):
        node = py_trees.composites.Selector(spec.name, memory=kind == "selector", children=kids)
    elif kind == "parallel":
        policy = (
            ParallelPolicy.SuccessOnAll()
            if spec.options["success"] == "all"
            else ParallelPolicy.SuccessOnOne()
        )
        node = py_trees.composites.Parallel(spec.name, policy=policy, children=kids)
    elif kind == "retry":
        node = py_trees.decorators.Retry(spec.name, kids[0], spec.options["attempts"])
    elif kind == "timeout":
        node = py_trees.decorators.Timeout(spec.name, kids[0], spec.options["timeout_s"])
    elif kind == "guard":
        reader = StateReader(ctx, f"{spec.name}.hand", spec.condition)
        node = py_trees.decorators.EternalGuard(spec.name, kids[0], lambda: reader.evaluate(spec.condition))
    elif kind == "condition":
        reader = StateReader(ctx, f"{spec.name}.hand", spec.condition)
        node = _Check(spec.name, lambda: reader.evaluate(spec.condition))
    elif kind == "try":
        cleanup = py_trees.composites.Sequence(
            "cleanup", memory=True, children=[kids[1], py_trees.behaviours.Failure("fail")]
        )
        node = py_trees.composites.Selector(spec.name, memory=True, children=[kids[0], cleanup])
    elif kind == "inverter":
        node = py_trees.decorators.Inverter(spec.name, kids[0])
    elif kind == "force_success":
        node = py_trees.decorators.FailureIsSuccess(spec.name, kids[0])
    elif kind == "force_failure":
        node = py_trees.decorators.SuccessIsFailure(spec.name, kids[0])
    elif kind == "repeat":
        times = spec.options["times"]
        node = py_trees.decorators.Repeat(spec.name, kids[0], -1 if times == "forever" else times)
    elif kind == "once":
        node = py_trees.decorators.OneShot(spec.name, kids[0], OneShotPolicy.ON_COMPLETION)
    else:
        raise ValueError(kind)
    if spec.on_failure:
        reasons = spec.on_failure
        last = ctx.report
        gate = _Check("gate", lambda: bool(last.failures) and last.failures[-1].reason in reasons)
        node = py_trees.composites.Sequence("gated", memory=True, children=[gate, node])
    return node


def _setup():
    """The mission and a factory of identical vehicles (one per tree, so both trees see the same states)."""
    dock = ROOT / "missions" / "dock.yaml"
    if dock.is_file():
        try:
            from iauv.tools.simulated import make_stub_vehicle
        except ModuleNotFoundError:
            make_stub_vehicle = None
        if make_stub_vehicle is not None:
            return load_mission(dock), lambda: make_stub_vehicle(0)
    return load_mission(TEST_MISSION), _Vehicle


def _time_ticks(root: Behaviour, vehicle, ticks: int) -> float:
    total = 0.0
    for _ in range(ticks):
        start = time.perf_counter()
        root.tick_once()
        total += time.perf_counter() - start
        if root.status != Status.RUNNING:
            root.stop(Status.INVALID)  # start the mission again
        vehicle.advance(DT_S)
    return total


def tick_overhead_ratio() -> float:
    mission, make_vehicle = _setup()
    trees = []
    for build in ("file", "hand"):
        vehicle = make_vehicle()
        ctx = MissionContext(vehicle=vehicle, rng=np.random.default_rng(0), report=RunReport())
        root = build_tree(mission, ctx).root if build == "file" else hand_built(mission.tree, ctx)
        trees.append((root, vehicle, ctx))
    ratios = []
    blocks = 15
    for _ in range(blocks):  # interleaved blocks over the same stretch of mission; the median resists noise
        a, b = (_time_ticks(root, vehicle, TICKS // blocks) for root, vehicle, _ in trees)
        ratios.append(a / b)
    for _, _, ctx in trees:
        ctx.release_blackboard()
    return float(np.median(ratios))


METRICS = {"tick_overhead_ratio": tick_overhead_ratio}

if __name__ == "__main__":
    print(f"tick_overhead_ratio {tick_overhead_ratio():.3f}")
