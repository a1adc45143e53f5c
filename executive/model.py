"""The mission file format: pydantic models of its parts, the resolved tree, and its JSON Schema.

A mission file (``docs/missions.md`` has the full guide)::

    mission: dock_and_turn
    description: Dock into the panel, then turn the valve.
    parameters:
      attempts: {type: int, default: 3, description: docking attempts}
    include: [lib/docking.yaml]          # files holding more `subtrees:`
    subtrees:
      settle:
        parameters: {seconds: {type: float, default: 2.0}}
        tree:
          wait: {duration_s: $seconds}
    tree:
      sequence:
        - call: {subtree: settle, args: {seconds: 5}}
          phase: Settling
        - retry:
            attempts: $attempts
            child: {fail: {reason: PANEL_LOST}}

A node is a mapping with exactly one *kind* key (a construct such as ``sequence`` or ``retry``, or a
registered behaviour name) and optionally ``name:``, ``phase:`` and, under a selector, ``on_failure:``.

The loader (:mod:`executive.loader`) turns the file into a :class:`Mission`: parameters substituted,
subtree calls expanded, every behaviour's parameters validated into its pydantic ``Params`` model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import pydantic
from pydantic import BaseModel, ConfigDict, Field

from iauv.executive.conditions import Condition

NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*$"
REASON_PATTERN = r"^[A-Z][A-Z0-9_]*$"
Name = Annotated[str, Field(pattern=NAME_PATTERN)]
Reason = Annotated[str, Field(pattern=REASON_PATTERN)]
ParamType = Literal["int", "float", "bool", "str", "list", "dict"]

COMPOSITES = ("sequence", "reactive_sequence", "selector", "reactive_selector", "parallel")
DECORATORS = ("retry", "timeout", "guard", "inverter", "force_success", "force_failure", "repeat", "once")
CONSTRUCTS = (*COMPOSITES, *DECORATORS, "try", "condition", "call")
COMMON_KEYS = ("name", "phase", "on_failure")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParameterDecl(_Model):
    """A declared mission or subtree parameter. Without ``default`` it must be given (args/overrides)."""

    type: ParamType = Field(description="int, float, bool, str, list or dict")
    default: Any = Field(default=None, description="Value used when the parameter is not given.")
    description: str = Field(default="", description="What the parameter means, with its unit.")

    @property
    def required(self) -> bool:
        return "default" not in self.model_fields_set


class SubtreeDef(_Model):
    description: str = ""
    parameters: dict[Name, ParameterDecl] = {}
    tree: dict[str, Any]


class LibraryFile(_Model):
    """A file brought in with ``include``: subtrees only (and its own includes)."""

    description: str = ""
    include: list[str] = []
    subtrees: dict[Name, SubtreeDef] = {}


class MissionFile(LibraryFile):
    mission: Name
    parameters: dict[Name, ParameterDecl] = {}
    tree: dict[str, Any]


# Bodies of the constructs (children are validated by the loader, node by node).
class ParallelBody(_Model):
    success: Literal["all", "one"]
    children: Annotated[list[Any], Field(min_length=1)]


class RetryBody(_Model):
    attempts: Annotated[int, Field(ge=1)]
    attempt_key: str | None = None
    child: Any


class TimeoutBody(_Model):
    timeout_s: Annotated[float, Field(gt=0)]
    child: Any


class GuardBody(_Model):
    condition: Any
    reason: Reason = "GUARD_FAILED"
    message: str = ""
    child: Any


class ChildBody(_Model):
    child: Any


class RepeatBody(_Model):
    times: Annotated[int, Field(ge=1)] | Literal["forever"]
    child: Any


class TryBody(_Model):
    body: Any
    cleanup: Any


class CallBody(_Model):
    subtree: Name
    args: dict[str, Any] = {}


BODY_MODELS: dict[str, type[BaseModel]] = {
    "parallel": ParallelBody, "retry": RetryBody, "timeout": TimeoutBody, "guard": GuardBody,
    "inverter": ChildBody, "force_success": ChildBody, "force_failure": ChildBody, "once": ChildBody,
    "repeat": RepeatBody, "try": TryBody, "call": CallBody,
}


@dataclass
class NodeSpec:
    """One node of a resolved mission tree, with where it was written."""

    kind: str                         # a construct keyword, or "behaviour"
    name: str
    file: str
    line: int
    column: int
    phase: str | None = None
    on_failure: tuple[str, ...] = ()
    children: list[NodeSpec] = field(default_factory=list)
    options: dict[str, Any] = field(default_factory=dict)
    behaviour: str | None = None
    params: BaseModel | None = None
    condition: Condition | None = None
    explicit_name: bool = False

    def walk(self):
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class Mission:
    name: str
    description: str
    file: str
    parameters: dict[str, Any]          # resolved values
    tree: NodeSpec
    files: list[str] = field(default_factory=list)   # every file read (the mission and its includes)


def first_error(exc: pydantic.ValidationError) -> dict[str, Any]:
    return exc.errors(include_url=False)[0]
