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

from iauv.executive import registry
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


# -----------------------------------------------------------------------------------------------------
# JSON Schema (for editors and for `iauv schema`)

_PARAM_REF = {"type": "string", "pattern": r"^\$[A-Za-z_][A-Za-z0-9_]*$",
              "description": "a reference to a mission or subtree parameter"}


def _with_refs(schema: dict) -> dict:
    return {"anyOf": [schema, _PARAM_REF]}


def _node_ref() -> dict:
    return {"$ref": "#/$defs/node"}


def mission_json_schema() -> dict:
    """A JSON Schema (2020-12) of mission and library files, with every registered behaviour's parameters."""
    defs: dict[str, Any] = {}
    kinds: dict[str, dict] = {}
    children = {"type": "array", "items": _node_ref(), "minItems": 1}
    for kind in ("sequence", "reactive_sequence", "selector", "reactive_selector"):
        kinds[kind] = children
    kinds["parallel"] = {"type": "object", "additionalProperties": False, "required": ["success", "children"],
                         "properties": {"success": {"enum": ["all", "one"]}, "children": children}}
    int_ge1 = _with_refs({"type": "integer", "minimum": 1})
    kinds["retry"] = {"type": "object", "additionalProperties": False, "required": ["attempts", "child"],
                      "properties": {"attempts": int_ge1, "attempt_key": {"type": "string"},
                                     "child": _node_ref()}}
    kinds["timeout"] = {"type": "object", "additionalProperties": False, "required": ["timeout_s", "child"],
                        "properties": {"timeout_s": _with_refs({"type": "number", "exclusiveMinimum": 0}),
                                       "child": _node_ref()}}
    kinds["guard"] = {"type": "object", "additionalProperties": False, "required": ["condition", "child"],
                      "properties": {"condition": {"$ref": "#/$defs/condition"},
                                     "reason": {"type": "string", "pattern": REASON_PATTERN},
                                     "message": {"type": "string"}, "child": _node_ref()}}
    for kind in ("inverter", "force_success", "force_failure", "once"):
        kinds[kind] = {"type": "object", "additionalProperties": False, "required": ["child"],
                       "properties": {"child": _node_ref()}}
    kinds["repeat"] = {"type": "object", "additionalProperties": False, "required": ["times", "child"],
                       "properties": {"times": {"anyOf": [{"type": "integer", "minimum": 1},
                                                          {"const": "forever"}, _PARAM_REF]},
                                      "child": _node_ref()}}
    kinds["try"] = {"type": "object", "additionalProperties": False, "required": ["body", "cleanup"],
                    "properties": {"body": _node_ref(), "cleanup": _node_ref()}}
    kinds["condition"] = {"$ref": "#/$defs/condition"}
    kinds["call"] = {"type": "object", "additionalProperties": False, "required": ["subtree"],
                     "properties": {"subtree": {"type": "string", "pattern": NAME_PATTERN},
                                    "args": {"type": "object"}}}
    for name, cls in registry.behaviours().items():
        schema = cls.Params.model_json_schema()
        for def_name, definition in schema.pop("$defs", {}).items():
            if def_name in defs and defs[def_name] != definition:
                raise ValueError(f"two behaviours define different models named '{def_name}'")
            defs[def_name] = definition
        props = {k: _with_refs(v) for k, v in schema.get("properties", {}).items()}
        body = {"type": "object", "additionalProperties": False, "properties": props,
                "description": schema.get("description", "")}
        if schema.get("required"):
            body["required"] = schema["required"]
            kinds[name] = body
        else:
            kinds[name] = {"anyOf": [body, {"type": "null"}]}
    common = {
        "name": {"type": "string"},
        "phase": {"type": "string"},
        "on_failure": {"anyOf": [{"type": "string", "pattern": REASON_PATTERN},
                                 {"type": "array", "items": {"type": "string", "pattern": REASON_PATTERN}}]},
    }
    node_variants = []
    for kind, body in kinds.items():
        node_variants.append({"type": "object", "additionalProperties": False, "required": [kind],
                              "properties": {**common, kind: body}})
    comparison = {"type": "object", "additionalProperties": False, "required": ["key", "op"],
                  "properties": {"key": {"type": "string"},
                                 "op": {"enum": ["==", "!=", "<", "<=", ">", ">=", "exists", "missing"]},
                                 "value": {}}}
    defs["condition"] = {"anyOf": [
        comparison,
        {"type": "object", "additionalProperties": False, "required": ["all"],
         "properties": {"all": {"type": "array", "items": {"$ref": "#/$defs/condition"}, "minItems": 1}}},
        {"type": "object", "additionalProperties": False, "required": ["any"],
         "properties": {"any": {"type": "array", "items": {"$ref": "#/$defs/condition"}, "minItems": 1}}},
        {"type": "object", "additionalProperties": False, "required": ["not"],
         "properties": {"not": {"$ref": "#/$defs/condition"}}},
    ]}
    defs["node"] = {"oneOf": node_variants}
    param_decl = {"type": "object", "additionalProperties": False, "required": ["type"],
                  "properties": {"type": {"enum": ["int", "float", "bool", "str", "list", "dict"]},
                                 "default": {}, "description": {"type": "string"}}}
    parameters = {"type": "object", "propertyNames": {"pattern": NAME_PATTERN},
                  "additionalProperties": param_decl}
    subtree = {"type": "object", "additionalProperties": False, "required": ["tree"],
               "properties": {"description": {"type": "string"}, "parameters": parameters,
                              "tree": _node_ref()}}
    library_props = {"description": {"type": "string"},
                     "include": {"type": "array", "items": {"type": "string"}},
                     "subtrees": {"type": "object", "propertyNames": {"pattern": NAME_PATTERN},
                                  "additionalProperties": subtree}}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://iauv.example/schemas/mission.json",
        "title": "iauv mission or subtree library",
        "oneOf": [
            {"type": "object", "additionalProperties": False, "required": ["mission", "tree"],
             "properties": {**library_props, "mission": {"type": "string", "pattern": NAME_PATTERN},
                            "parameters": parameters, "tree": _node_ref()}},
            {"type": "object", "additionalProperties": False, "required": ["subtrees"],
             "properties": library_props},
        ],
        "$defs": defs,
    }


def describe_validation_error(err: dict[str, Any]) -> str:
    """One readable phrase for one pydantic error: ``'attempts' must be >= 1``."""
    loc = [str(p) for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
    loc = [p for p in loc if p not in ("int", "float", "str", "literal['forever']", "constrained-int")]
    where = ".".join(loc)
    kind = err["type"]
    ctx = err.get("ctx") or {}
    if kind == "extra_forbidden":
        return f"unknown key '{loc[-1]}'"
    if kind == "missing":
        return f"missing required key '{where}'"
    bounds = {"greater_than_equal": (">=", "ge"), "greater_than": (">", "gt"),
              "less_than_equal": ("<=", "le"), "less_than": ("<", "lt")}
    if kind in bounds:
        symbol, name = bounds[kind]
        return f"'{where}' must be {symbol} {ctx.get(name)}"
    msg = err["msg"]
    return f"'{where}': {msg}" if where else msg


def first_error(exc: pydantic.ValidationError) -> dict[str, Any]:
    return exc.errors(include_url=False)[0]
