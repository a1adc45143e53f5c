"""Generic behaviours, useful in every mission and in tests of mission logic.

==================  ==========================================================================
``wait``            RUNNING until ``duration_s`` of mission time has passed, then SUCCESS
``set_blackboard``  writes ``value`` to the run's blackboard ``key``; SUCCESS
``log``             logs ``message`` (logger ``iauv.mission``); SUCCESS
``succeed``         SUCCESS at once
``fail``            records a failure with ``reason`` and ``message``; FAILURE at once
``idle``            RUNNING for ever (a placeholder, or a branch that only a decorator ends)
``stop_vehicle``    cancels every motion and arm request (zero thrust, arm still); SUCCESS
==================  ==========================================================================

Example::

    sequence:
      - log: {message: "waiting for the current to settle"}
      - wait: {duration_s: 5}
      - set_blackboard: {key: settled, value: true}
"""

from __future__ import annotations

import logging
import re
from typing import Any

from py_trees.common import Access, Status
from pydantic import BaseModel, ConfigDict, Field, field_validator

from iauv.behaviours.base import IauvBehaviour, MissionContext
from iauv.executive.registry import register_behaviour

LOG = logging.getLogger("iauv.mission")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


@register_behaviour("wait")
class Wait(IauvBehaviour):
    """Wait for a duration of mission time (simulated time with the stub vehicle)."""

    class Params(_Params):
        duration_s: float = Field(ge=0, description="How long to wait (s, mission clock).")

    def initialise(self) -> None:
        self._until_s = self.now_s() + self.params.duration_s

    def update(self) -> Status:
        remaining_s = self._until_s - self.now_s()
        if remaining_s <= 1e-9:
            return Status.SUCCESS
        self.feedback_message = f"{remaining_s:.1f} s left"
        return Status.RUNNING


@register_behaviour("set_blackboard")
class SetBlackboard(IauvBehaviour):
    """Write a value to the run's blackboard; conditions read it as ``blackboard.<key>``."""

    class Params(_Params):
        key: str = Field(description="Blackboard key, e.g. 'valve.turned' (dots make namespaces).")
        value: Any = Field(description="Any YAML value: number, string, boolean, list or mapping.")

        @field_validator("key")
        @classmethod
        def _key_is_a_name(cls, key: str) -> str:
            if not _KEY.match(key):
                raise ValueError("must be dot-separated names of letters, digits and '_'")
            return key

    def __init__(self, name: str, params: BaseModel, context: MissionContext) -> None:
        super().__init__(name, params, context)
        self._key = self.params.key.replace(".", "/")
        self._client = context.blackboard_client(f"{name}")
        self._client.register_key(key=self._key, access=Access.WRITE)

    def update(self) -> Status:
        self._client.set(self._key, self.params.value)
        return Status.SUCCESS


@register_behaviour("log")
class Log(IauvBehaviour):
    """Log a message at mission time (to the ``iauv.mission`` logger)."""

    class Params(_Params):
        message: str = Field(description="The text to log.")
        level: str = Field(default="info", pattern="^(debug|info|warning|error)$",
                           description="Log level: debug, info, warning or error.")

    def update(self) -> Status:
        getattr(LOG, self.params.level)("[%.1f s] %s", self.now_s(), self.params.message)
        return Status.SUCCESS


@register_behaviour("succeed")
class Succeed(IauvBehaviour):
    """Succeed at once."""

    def update(self) -> Status:
        return Status.SUCCESS


@register_behaviour("fail")
class Fail(IauvBehaviour):
    """Fail at once with a reason code (for tests of recovery branches, or to end a mission on purpose)."""

    class Params(_Params):
        reason: str = Field(default="FAILED", pattern="^[A-Z][A-Z0-9_]*$",
                            description="Reason code recorded with the failure (UPPER_SNAKE_CASE).")
        message: str = Field(default="failed on purpose", description="Human-readable explanation.")

    def update(self) -> Status:
        return self.fail(self.params.reason, self.params.message)


@register_behaviour("idle")
class Idle(IauvBehaviour):
    """Stay RUNNING for ever; only a decorator (timeout, guard) or a parallel sibling ends it."""

    def update(self) -> Status:
        return Status.RUNNING


@register_behaviour("stop_vehicle")
class StopVehicle(IauvBehaviour):
    """Cancel every motion and arm request: zero thrust, arm still (the vehicle then drifts)."""

    def update(self) -> Status:
        self.vehicle.safe_stop()
        return Status.SUCCESS
