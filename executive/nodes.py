"""The mission language's own composites and decorators (the rest are py-trees' own classes).

Each node states exactly what it returns for each child status, and what it does when halted (stopped
with INVALID by a parent). The truth tables are in ``docs/missions.md``; in short:

- :class:`RetryNode` (``retry``): child FAILURE -> try again (RUNNING) until ``attempts`` attempts have
  failed, then FAILURE; SUCCESS -> SUCCESS. ``attempt`` is the current attempt number (1-based), also
  written to the blackboard under ``attempt_key`` if given.
- :class:`TimeoutNode` (``timeout``): the deadline runs on the mission clock (simulated time with the stub
  vehicle). Checked *before* the child is ticked: past the deadline, a RUNNING child is halted, a failure
  ``TIMEOUT`` is recorded and the node returns FAILURE; otherwise it returns the child's status.
- :class:`GuardNode` (``guard``): the condition is checked before every tick of the child (the first too).
  False -> the child is halted (if running), the failure ``reason`` is recorded, FAILURE. True -> the
  child's status.
- :class:`TryNode` (``try``): ticks ``body``; SUCCESS -> SUCCESS; FAILURE -> ticks ``cleanup`` to
  completion (over as many ticks as it needs), then FAILURE whatever the cleanup returned. Halted while the
  body runs (or while the cleanup runs), the node hands its cleanup branch to the run
  (``context.cleanups``) and the runner finishes it beside the tree.
- :class:`FailureGate` (a selector child with ``on_failure:``): when entered, runs its child only if the
  most recent failure recorded since the selector started has one of the listed reasons; otherwise FAILURE
  without ticking it.
- :class:`ConditionNode` (``condition``): SUCCESS if the condition holds, else FAILURE (never RUNNING;
  records no failure).
"""

from __future__ import annotations

import typing

from py_trees.behaviour import Behaviour
from py_trees.common import Access, Status
from py_trees.composites import Composite, Selector
from py_trees.decorators import Decorator, Retry

from iauv.behaviours.base import MissionContext
from iauv.executive.conditions import Condition, StateReader, describe


class RetryNode(Retry):
    """``retry``: up to ``attempts`` attempts of the child; exposes the attempt number."""

    def __init__(
        self,
        name: str,
        child: Behaviour,
        attempts: int,
        context: MissionContext,
        attempt_key: str | None = None,
    ) -> None:
        super().__init__(name=name, child=child, num_failures=attempts)
        self._key = attempt_key.replace(".", "/") if attempt_key else None
        self._client = None
        if self._key:
            self._client = context.blackboard_client(f"{name}.attempt")
            self._client.register_key(key=self._key, access=Access.WRITE)

    @property
    def attempt(self) -> int:
        return min(self.failures + 1, self.num_failures)

    def initialise(self) -> None:
        super().initialise()
        self._publish()

    def update(self) -> Status:
        status = super().update()
        if status == Status.RUNNING and self.decorated.status == Status.FAILURE:
            self._publish()
        return status

    def _publish(self) -> None:
        if self._client is not None:
            self._client.set(self._key, self.attempt)


class TimeoutNode(Decorator):
    """``timeout``: fail with reason TIMEOUT when the child runs past ``timeout_s`` of mission time."""

    def __init__(self, name: str, child: Behaviour, timeout_s: float, context: MissionContext) -> None:
        super().__init__(name=name, child=child)
        self.timeout_s = timeout_s
        self.context = context
        self.deadline_s = 0.0

    def initialise(self) -> None:
        self.deadline_s = self.context.now_s() + self.timeout_s
        self.feedback_message = ""

    def tick(self) -> typing.Iterator[Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        now_s = self.context.now_s()
        if now_s >= self.deadline_s - 1e-9 and self.decorated.status == Status.RUNNING:
            _abort(self, self.context, "TIMEOUT",
                   f"'{self.decorated.name}' still running after {self.timeout_s:g} s")
            yield self
            return
        yield from Decorator.tick(self)

    def update(self) -> Status:
        return self.decorated.status


def _abort(node: Decorator, context: MissionContext, reason: str, message: str) -> None:
    """End a decorator with FAILURE: halt its running child and record the failure with its reason."""
    if node.decorated.status == Status.RUNNING:
        node.decorated.stop(Status.INVALID)
    node.feedback_message = f"{reason}: {message}"
    context.report.add_failure(node=node.name, reason=reason, message=message, t_s=context.now_s())
    node.stop(Status.FAILURE)


class GuardNode(Decorator):
    """``guard``: run the child while the condition holds; fail with ``reason`` when it turns false."""

    def __init__(
        self,
        name: str,
        child: Behaviour,
        condition: Condition,
        reason: str,
        message: str,
        context: MissionContext,
    ) -> None:
        super().__init__(name=name, child=child)
        self.condition = condition
        self.reason = reason
        self.message = message or f"condition no longer holds: {describe(condition)}"
        self.context = context
        self.reader = StateReader(context, f"{name}.guard", condition)

    def tick(self) -> typing.Iterator[Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        if not self.reader.evaluate(self.condition):
            _abort(self, self.context, self.reason, self.message)
            yield self
            return
        yield from Decorator.tick(self)

    def update(self) -> Status:
        return self.decorated.status


class ConditionNode(Behaviour):
    """``condition``: SUCCESS if it holds now, else FAILURE."""

    def __init__(self, name: str, condition: Condition, context: MissionContext) -> None:
        super().__init__(name=name)
        self.condition = condition
        self.reader = StateReader(context, f"{name}.condition", condition)

    def update(self) -> Status:
        return Status.SUCCESS if self.reader.evaluate(self.condition) else Status.FAILURE


class RecoverySelector(Selector):
    """A selector that remembers how many failures had been recorded when it started (for gates)."""

    def __init__(self, name: str, memory: bool, children: list[Behaviour], context: MissionContext) -> None:
        super().__init__(name=name, memory=memory, children=children)
        self.context = context
        self.failure_mark = 0

    def initialise(self) -> None:
        self.failure_mark = len(self.context.report.failures)


class FailureGate(Decorator):
    """``on_failure: [REASON, ...]`` on a selector child: enter only after a failure with one of them."""

    def __init__(
        self, name: str, child: Behaviour, reasons: tuple[str, ...], context: MissionContext
    ) -> None:
        super().__init__(name=name, child=child)
        self.reasons = reasons
        self.context = context

    def _open(self) -> bool:
        mark = getattr(self.parent, "failure_mark", 0)
        recent = self.context.report.failures[mark:]
        return bool(recent) and recent[-1].reason in self.reasons

    def tick(self) -> typing.Iterator[Behaviour]:
        if self.status != Status.RUNNING and not self._open():
            self.feedback_message = f"skipped: last failure is not one of {', '.join(self.reasons)}"
            if self.decorated.status != Status.INVALID:
                self.decorated.stop(Status.INVALID)
            self.stop(Status.FAILURE)
            yield self
            return
        yield from Decorator.tick(self)

    def update(self) -> Status:
        return self.decorated.status


class TryNode(Composite):
    """``try``: run ``body``; on its failure (or when halted) run ``cleanup``; return the body's result."""

    def __init__(self, name: str, body: Behaviour, cleanup: Behaviour, context: MissionContext) -> None:
        super().__init__(name=name, children=[body, cleanup])
        self.body = body
        self.cleanup = cleanup
        self.context = context
        self.cleaning = False

    def initialise(self) -> None:
        if self.cleanup in self.context.cleanups:  # re-entered before a handed-over cleanup finished
            self.context.cleanups.remove(self.cleanup)
            self.cleanup.stop(Status.INVALID)
        self.cleaning = False

    def tick(self) -> typing.Iterator[Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        if not self.cleaning:
            self.current_child = self.body
            yield from self.body.tick()
            if self.body.status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            if self.body.status == Status.SUCCESS:
                self.stop(Status.SUCCESS)
                yield self
                return
            self.cleaning = True
            if self.cleanup.status != Status.INVALID:
                self.cleanup.stop(Status.INVALID)
        self.current_child = self.cleanup
        yield from self.cleanup.tick()
        if self.cleanup.status == Status.RUNNING:
            self.status = Status.RUNNING
        else:
            self.cleaning = False
            self.stop(Status.FAILURE)
        yield self

    def stop(self, new_status: Status = Status.INVALID) -> None:
        if new_status == Status.INVALID and self.status == Status.RUNNING:
            if self.body.status == Status.RUNNING:
                self.body.stop(Status.INVALID)
                if self.cleanup.status != Status.INVALID:
                    self.cleanup.stop(Status.INVALID)
            # the cleanup (fresh, or part-way through) carries on beside the tree
            if self.cleanup not in self.context.cleanups:
                self.context.cleanups.append(self.cleanup)
            self.cleaning = False
            self.current_child = None
            self.terminate(new_status)
            self.status = new_status
            self.iterator = self.tick()
            return
        Composite.stop(self, new_status)


def halt(root: Behaviour) -> None:
    """Halt a (sub)tree: stop it with INVALID, which stops every running descendant."""
    if root.status != Status.INVALID:
        root.stop(Status.INVALID)


__all__ = [
    "ConditionNode",
    "FailureGate",
    "GuardNode",
    "RecoverySelector",
    "RetryNode",
    "TimeoutNode",
    "TryNode",
    "halt",
]
