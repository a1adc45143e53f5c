"""What every iauv behaviour is built on: the run's context and the behaviour base class.

A behaviour is a :class:`py_trees.behaviour.Behaviour` that also receives a validated parameter model and
the :class:`MissionContext` of the run. It reads the vehicle through :mod:`vehicles.hal`, records failures
as structured data with a reason code, and reads the simulated (or wall) clock through ``now_s()``::

    from pydantic import BaseModel, ConfigDict, Field

    class HoldDepth(IauvBehaviour):
        '''Hold a depth with a pose request on z until the child's time is up.'''

        class Params(BaseModel):
            model_config = ConfigDict(extra="forbid", frozen=True)
            depth_m: float = Field(description="Depth to hold (NED z, m).")

        def update(self) -> Status:
            if self.vehicle.navigation.estimate().position_m[2] > 25.0:
                return self.fail("TOO_DEEP", "the vehicle sank below 25 m")
            ...
            return Status.RUNNING

    registry.register("hold_depth", HoldDepth)    # an iauv.executive.registry.BehaviourRegistry

Rules for behaviour authors:

- ``__init__`` must not touch the vehicle (``iauv show`` builds trees without one); use ``initialise()``.
- Vehicle events arrive once per tick in ``self.context.events`` (the runner is the only reader of
  ``vehicle.events()``, so no behaviour can swallow another's event).
- Randomness comes only from ``self.context.rng``, the run's ``numpy.random.Generator``.
- The blackboard is reached only through ``self.context.blackboard_client(...)``: every run has its own
  namespace, so two runs in one process never see each other's keys.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import py_trees
import pydantic
from py_trees.common import Status

from iauv.behaviours.record import RunReport
from iauv.vehicles.hal import Event, Vehicle

_RUN_IDS = itertools.count(1)


class NoParams(pydantic.BaseModel):
    """The parameter model of a behaviour that takes none."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)


class _ZeroClock:
    """The clock of a context with no vehicle (drawing or checking a tree): always 0."""

    def now_s(self) -> float:
        return 0.0


@dataclass
class MissionContext:
    """Everything a run hands to its behaviours.

    ``vehicle`` may be None when a tree is only drawn or checked, never when it is ticked. ``clock`` defaults
    to the vehicle's clock. ``namespace`` is the run's private blackboard namespace (unique in the process).
    ``events`` holds the vehicle events read by the runner at the start of the current tick.
    ``cleanups`` is where a halted ``try`` node hands its cleanup branch so the runner can finish it.
    """

    vehicle: Vehicle | None
    rng: np.random.Generator
    report: RunReport
    clock: Any = None
    namespace: str = ""
    events: list[Event] = field(default_factory=list)
    cleanups: list[py_trees.behaviour.Behaviour] = field(default_factory=list)
    _clients: list[py_trees.blackboard.Client] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if self.clock is None:
            self.clock = self.vehicle.clock if self.vehicle is not None else _ZeroClock()
        if not self.namespace:
            self.namespace = f"/iauv_run_{next(_RUN_IDS)}"

    def now_s(self) -> float:
        return float(self.clock.now_s())

    def blackboard_client(self, name: str) -> py_trees.blackboard.Client:
        """A py-trees blackboard client confined to this run's namespace."""
        client = py_trees.blackboard.Client(name=name, namespace=self.namespace)
        self._clients.append(client)
        return client

    def release_blackboard(self) -> None:
        """Forget every key of this run and unregister its clients (the runner calls it at the end)."""
        storage = py_trees.blackboard.Blackboard.storage
        prefix = self.namespace + "/"
        for key in [k for k in storage if k.startswith(prefix)]:
            del storage[key]
        for client in self._clients:
            client.unregister(clear=False)
        self._clients.clear()


class IauvBehaviour(py_trees.behaviour.Behaviour):
    """Base class of every registered behaviour.

    Subclasses define a nested pydantic ``Params`` model (units in the field names, a ``description`` per
    field) and implement ``update()`` (and usually ``initialise()`` / ``terminate()``) as in py-trees.
    """

    Params: ClassVar[type[pydantic.BaseModel]] = NoParams
    registered_name: ClassVar[str] = ""

    def __init__(self, name: str, params: pydantic.BaseModel, context: MissionContext) -> None:
        super().__init__(name=name)
        self.params = params
        self.context = context

    @property
    def vehicle(self) -> Vehicle:
        vehicle = self.context.vehicle
        if vehicle is None:
            raise RuntimeError(f"behaviour '{self.name}' was ticked without a vehicle")
        return vehicle

    def now_s(self) -> float:
        """The run's clock (simulated time with the stub vehicle), in seconds."""
        return self.context.now_s()

    def fail(self, reason: str, message: str) -> Status:
        """Record a structured failure (node, reason code, message, time) and return FAILURE.

        Reason codes are UPPER_SNAKE_CASE words a mission can branch on: ``PANEL_LOST``, ``TIMEOUT``,
        ``NOT_SEATED``...
        """
        self.feedback_message = f"{reason}: {message}"
        self.context.report.add_failure(node=self.name, reason=reason, message=message, t_s=self.now_s())
        return Status.FAILURE

    def attempt(self) -> int:
        """The attempt number (1-based) of the nearest enclosing ``retry``, or 1 if there is none."""
        node = self.parent
        while node is not None:
            current = getattr(node, "attempt", None)
            if isinstance(current, int):
                return current
            node = node.parent
        return 1


BehaviourFactory = Callable[[str, pydantic.BaseModel, MissionContext], py_trees.behaviour.Behaviour]
