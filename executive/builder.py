"""Turn a resolved :class:`executive.model.Mission` into a py-trees tree.

Mission-language constructs map to py-trees classes where py-trees has them, and to the nodes of
:mod:`executive.nodes` where the semantics differ (simulated-clock timeout, guard with a reason, try/cleanup,
retry with its attempt number):

=====================  =========================================================
``sequence``            ``py_trees.composites.Sequence(memory=True)``
``reactive_sequence``   ``py_trees.composites.Sequence(memory=False)``
``selector``            ``py_trees.composites.Selector(memory=True)``
``reactive_selector``   ``py_trees.composites.Selector(memory=False)``
``parallel``            ``py_trees.composites.Parallel`` (SuccessOnAll(synchronise) / SuccessOnOne)
``inverter``            ``py_trees.decorators.Inverter``
``force_success``       ``py_trees.decorators.FailureIsSuccess``
``force_failure``       ``py_trees.decorators.SuccessIsFailure``
``repeat``              ``py_trees.decorators.Repeat`` (``forever`` = -1)
``once``                ``py_trees.decorators.OneShot(ON_COMPLETION)``
=====================  =========================================================

``substitutions`` replace behaviours by test doubles from outside, without editing the mission file:
``build_tree(mission, context, substitutions={"go_to_approach_waypoint": lambda name, params, ctx:
Succeed(name, params, ctx)})`` (``Succeed`` from :mod:`iauv.behaviours.common`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from py_trees import composites, decorators
from py_trees.behaviour import Behaviour
from py_trees.common import OneShotPolicy, ParallelPolicy

from iauv.behaviours.base import BehaviourFactory, MissionContext
from iauv.executive import registry
from iauv.executive.model import Mission, NodeSpec
from iauv.executive.nodes import (
    ConditionNode,
    FailureGate,
    GuardNode,
    RecoverySelector,
    RetryNode,
    TimeoutNode,
    TryNode,
)


@dataclass
class BuiltTree:
    root: Behaviour
    context: MissionContext
    phases: list[tuple[Behaviour, str]]  # nodes marked ``phase:``, in tree order
    sources: dict[int, NodeSpec]  # id(node) -> the spec it came from (file, line, column)


def build_tree(
    mission: Mission | NodeSpec,
    context: MissionContext,
    substitutions: Mapping[str, BehaviourFactory] | None = None,
) -> BuiltTree:
    """Build the py-trees tree of ``mission`` (or of one resolved node) for the run ``context``."""
    spec = mission.tree if isinstance(mission, Mission) else mission
    builder = _Builder(context, dict(substitutions or {}))
    root = builder.node(spec)
    order = {id(node): index for index, node in enumerate(_preorder(root))}
    phases = sorted(builder.phases, key=lambda item: order[id(item[0])])  # parents before children
    return BuiltTree(root=root, context=context, phases=phases, sources=builder.sources)


def _preorder(node: Behaviour):
    yield node
    for child in node.children:
        yield from _preorder(child)


class _Builder:
    def __init__(self, context: MissionContext, substitutions: dict[str, BehaviourFactory]) -> None:
        self.context = context
        self.substitutions = substitutions
        unknown = sorted(set(substitutions) - set(registry.behaviours()))
        if unknown:
            raise KeyError(f"substitution for unknown behaviour '{unknown[0]}'")
        self.phases: list[tuple[Behaviour, str]] = []
        self.sources: dict[int, NodeSpec] = {}

    def node(self, spec: NodeSpec) -> Behaviour:
        node = self._make(spec)
        if spec.phase:
            self.phases.append((node, spec.phase))
        self.sources[id(node)] = spec
        return node

    def _make(self, spec: NodeSpec) -> Behaviour:
        ctx = self.context
        kind = spec.kind
        if kind == "behaviour" or spec.behaviour is not None:
            assert spec.behaviour is not None and spec.params is not None
            factory = self.substitutions.get(spec.behaviour) or registry.behaviours()[spec.behaviour]
            return factory(spec.name, spec.params, ctx)
        if kind in ("sequence", "reactive_sequence"):
            return composites.Sequence(
                name=spec.name, memory=kind == "sequence", children=[self.node(c) for c in spec.children]
            )
        if kind in ("selector", "reactive_selector"):
            memory = kind == "selector"
            if any(c.on_failure for c in spec.children):
                children = [self._gated(c) for c in spec.children]
                return RecoverySelector(name=spec.name, memory=memory, children=children, context=ctx)
            return composites.Selector(
                name=spec.name, memory=memory, children=[self.node(c) for c in spec.children]
            )
        if kind == "parallel":
            policy = (
                ParallelPolicy.SuccessOnAll(synchronise=True)
                if spec.options["success"] == "all"
                else ParallelPolicy.SuccessOnOne()
            )
            return composites.Parallel(
                name=spec.name, policy=policy, children=[self.node(c) for c in spec.children]
            )
        if kind == "condition":
            assert spec.condition is not None
            return ConditionNode(spec.name, spec.condition, ctx)
        if kind == "try":
            body, cleanup = (self.node(c) for c in spec.children)
            return TryNode(spec.name, body, cleanup, ctx)
        child = self.node(spec.children[0])
        if kind == "retry":
            return RetryNode(spec.name, child, spec.options["attempts"], ctx, spec.options.get("attempt_key"))
        if kind == "timeout":
            return TimeoutNode(spec.name, child, spec.options["timeout_s"], ctx)
        if kind == "guard":
            assert spec.condition is not None
            return GuardNode(
                spec.name, child, spec.condition, spec.options["reason"], spec.options["message"], ctx
            )
        if kind == "inverter":
            return decorators.Inverter(name=spec.name, child=child)
        if kind == "force_success":
            return decorators.FailureIsSuccess(name=spec.name, child=child)
        if kind == "force_failure":
            return decorators.SuccessIsFailure(name=spec.name, child=child)
        if kind == "repeat":
            times = spec.options["times"]
            return decorators.Repeat(
                name=spec.name, child=child, num_success=-1 if times == "forever" else times
            )
        if kind == "once":
            return decorators.OneShot(name=spec.name, child=child, policy=OneShotPolicy.ON_COMPLETION)
        raise ValueError(f"cannot build node kind '{kind}'")  # the loader admits no other kind

    def _gated(self, spec: NodeSpec) -> Behaviour:
        node = self.node(spec)
        if not spec.on_failure:
            return node
        return FailureGate(f"on {' | '.join(spec.on_failure)}", node, spec.on_failure, self.context)
