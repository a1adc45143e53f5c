"""The JSON Schema of mission files, shaped for editors (``iauv schema``).

The loader (``executive/loader.py``) is the authority on what a mission file means; this schema states the
same rules for an editor's YAML language server (yaml-language-server, the engine of the VS Code YAML
extension) and for validators such as ``jsonschema``, and it is shaped for what they do with it:

- **A mission file and a library file are told apart first**, by a key: a file with ``subtrees`` and no
  ``mission`` is a library file (``description``, ``include``, ``subtrees`` only), anything else is a
  mission file and needs ``mission`` and ``tree`` (an ``if``/``then``/``else``, not a ``oneOf`` of the two,
  so a mistake in a mission is never reported as a mismatch with the library alternative). ``tree`` and
  ``parameters`` need ``mission`` (``dependentRequired``).
- **A node is one object schema** whose properties are every construct and behaviour, each with its
  description (hover) and its fields; ``name``, ``phase``, ``on_failure`` beside them. Completion offers
  each kind once. *Exactly one kind* is stated without alternatives: one ``dependentSchemas`` entry per kind
  allows only that kind beside the common keys, and a node made of common keys only is an error with its own
  message. A misspelt key is reported as one unknown key, not also as a missing ``sequence``.
- **Conditions** (``guard.condition``, the ``condition`` node) are one object schema too: a comparison
  (``key``, ``op``, ``value``) or one of ``all``, ``any``, ``not``.
- **Top-level keys** are properties of the root, so they complete and hover in an empty file.

Every behaviour's description is its class docstring with a line per parameter (type, default, unit in
the name; also as ``markdownDescription``, which editors prefer for hover), every construct's is the
one-paragraph semantics of ``docs/missions.md``. A value that is exactly ``$name`` (a parameter reference)
is accepted wherever a number or other typed value is.
"""

from __future__ import annotations

import inspect
from typing import Any

from iauv.executive import registry
from iauv.executive.model import COMMON_KEYS, CONSTRUCTS, NAME_PATTERN, REASON_PATTERN

SCHEMA_ID = "https://iauv.example/schemas/mission.json"

PARAM_REF = {"type": "string", "pattern": r"^\$[A-Za-z_][A-Za-z0-9_]*$",
             "description": "A reference to a mission or subtree parameter ($name)."}
NO_KIND_MESSAGE = ("a node needs one behaviour or construct key (sequence, selector, retry, wait, push, ...) "
                   "beside name, phase and on_failure")
NO_KIND = "behaviour or construct"   # the stand-in required key of a node without a kind

#: Construct descriptions (hover text), after docs/missions.md ("Nodes").
CONSTRUCT_DOCS = {
    "sequence": "Children in order, with memory: FAILURE as soon as a child fails, RUNNING while a child "
                "runs (resumed on the next tick), SUCCESS when all succeeded.",
    "reactive_sequence": "Children in order without memory: every tick starts again from the first "
                         "child, so a condition that turns false fails the sequence and halts the running "
                         "child.",
    "selector": "Fallback with memory: SUCCESS as soon as a child succeeds, RUNNING while a child runs, "
                "FAILURE when all failed. A child with on_failure is entered only after those failure "
                "reasons.",
    "reactive_selector": "Fallback without memory: higher-priority children are re-checked every tick; "
                         "one that starts to succeed or run halts the lower one.",
    "parallel": "Every child ticked every tick. success: all - SUCCESS when every child has succeeded; "
                "success: one - SUCCESS as soon as one does; FAILURE as soon as one fails. Running children "
                "are halted when the parallel finishes.",
    "retry": "Runs its child again after a FAILURE, up to attempts attempts; SUCCESS on the child's "
             "first success. The attempt number (1-based) is seen by the behaviours below it and, with "
             "attempt_key, written to the blackboard.",
    "timeout": "FAILURE with reason TIMEOUT (child halted) if the child is still running after timeout_s of "
               "mission time; otherwise the child's status.",
    "guard": "Checks condition before every tick of the child; when it is false the child is halted and the "
             "guard fails with reason (default GUARD_FAILED). The paper's homing abort.",
    "inverter": "SUCCESS when the child fails, FAILURE when it succeeds.",
    "force_success": "SUCCESS when the child finishes, whatever it returned (its failure is still recorded).",
    "force_failure": "FAILURE when the child finishes, whatever it returned.",
    "repeat": "Runs its child times times (or forever), SUCCESS after the last success; FAILURE as soon as "
              "the child fails.",
    "once": "Ticks its child until it finishes, then returns that status ever after without ticking it.",
    "try": "Runs body; if it fails (or is halted) runs cleanup, then FAILURE whatever the cleanup returned. "
           "SUCCESS when the body succeeds (cleanup not run).",
    "condition": "SUCCESS if the condition holds now, FAILURE otherwise (never RUNNING, records no failure).",
    "call": "Calls a subtree (of this file or an included library) with args; the called tree takes the "
            "call's name and phase.",
}

COMMON_DOCS = {
    "name": "The node's name in drawings, progress lines and failure records (default: its kind, or the "
            "subtree name for a call).",
    "phase": "Marks the node as a phase of the mission: it appears in the run summary's timeline.",
    "on_failure": "Only on a child of a selector: the child is entered only if the most recent failure "
                  "since the selector started has one of these reasons (UPPER_SNAKE_CASE).",
}


def with_refs(schema: dict) -> dict:
    """``schema`` or a ``$parameter`` reference."""
    return {"anyOf": [schema, PARAM_REF]}


def node_ref() -> dict:
    return {"$ref": "#/$defs/node"}


def _strip_titles(schema: Any) -> Any:
    """pydantic's generated ``title`` keys, dropped: editors show them as labels beside the descriptions."""
    if isinstance(schema, dict):
        return {k: (dict((name, _strip_titles(v)) for name, v in value.items()) if k == "properties"
                    else _strip_titles(value))
                for k, value in schema.items() if not (k == "title" and isinstance(value, str))}
    if isinstance(schema, list):
        return [_strip_titles(v) for v in schema]
    return schema


def behaviour_doc(name: str, *, markdown: bool = False) -> str:
    """A behaviour's hover text: its docstring, then one line per parameter; with ``markdown`` the
    docstring's literals (````x````) and the parameter names as Markdown code."""
    cls = registry.behaviours()[name]
    text = inspect.cleandoc(cls.__doc__ or name)
    lines = [text.replace("``", "`") if markdown else text]
    described = registry.describe(name)["parameters"]
    if described:
        lines.append("")
        lines.append("Parameters:")
        for pname, p in described.items():
            default = "required" if p["required"] else f"default {p['default']!r}"
            shown = f"`{pname}`" if markdown else pname
            lines.append(f"- {shown} ({p['type']}, {default}): {p['description']}")
    return "\n".join(lines)


def _construct_bodies() -> dict[str, dict]:
    children = {"type": "array", "items": node_ref(), "minItems": 1, "description": "The child nodes."}
    child = {**node_ref(), "description": "The decorated node."}

    def obj(required: list[str], **props: dict) -> dict:
        return {"type": "object", "additionalProperties": False, "required": required, "properties": props}

    bodies: dict[str, dict] = {kind: children for kind in ("sequence", "reactive_sequence", "selector",
                                                           "reactive_selector")}
    bodies["parallel"] = obj(["success", "children"], children=children,
                             success={"enum": ["all", "one"], "description": "all: every child must "
                                      "succeed; one: the first success ends the parallel."})
    bodies["retry"] = obj(["attempts", "child"], child=child,
                          attempts={**with_refs({"type": "integer", "minimum": 1}),
                                    "description": "Attempts in all (>= 1)."},
                          attempt_key={"type": "string", "description": "Blackboard key that receives the "
                                       "attempt number (e.g. dock.attempt)."})
    bodies["timeout"] = obj(["timeout_s", "child"], child=child,
                            timeout_s={**with_refs({"type": "number", "exclusiveMinimum": 0}),
                                       "description": "Deadline in mission time (s, > 0)."})
    bodies["guard"] = obj(["condition", "child"], child=child,
                          condition={"$ref": "#/$defs/condition"},
                          reason={"type": "string", "pattern": REASON_PATTERN,
                                  "description": "Failure reason when the condition is false (default "
                                                 "GUARD_FAILED)."},
                          message={"type": "string", "description": "Failure message."})
    for kind in ("inverter", "force_success", "force_failure", "once"):
        bodies[kind] = obj(["child"], child=child)
    bodies["repeat"] = obj(["times", "child"], child=child,
                           times={"anyOf": [{"type": "integer", "minimum": 1}, {"const": "forever"},
                                            PARAM_REF],
                                  "description": "How many successes (>= 1), or forever."})
    bodies["try"] = obj(["body", "cleanup"],
                        body={**node_ref(), "description": "The node to run."},
                        cleanup={**node_ref(), "description": "Run when the body fails or is halted."})
    bodies["condition"] = {"$ref": "#/$defs/condition"}
    bodies["call"] = obj(["subtree"],
                         subtree={"type": "string", "pattern": NAME_PATTERN,
                                  "description": "Name of a subtree of this file or of an included library."},
                         args={"type": "object", "description": "Values of the subtree's parameters."})
    assert set(bodies) == set(CONSTRUCTS)
    return bodies


def _behaviour_bodies(defs: dict[str, Any]) -> dict[str, dict]:
    bodies = {}
    for name, cls in registry.behaviours().items():
        schema = _strip_titles(cls.Params.model_json_schema())
        for def_name, definition in schema.pop("$defs", {}).items():
            if def_name in defs and defs[def_name] != definition:
                raise ValueError(f"two behaviours define different models named '{def_name}'")
            defs[def_name] = definition
        props = {}
        for pname, prop in schema.get("properties", {}).items():
            props[pname] = {**with_refs({k: v for k, v in prop.items() if k != "description"}),
                            **({"description": prop["description"]} if "description" in prop else {})}
        body: dict[str, Any] = {"type": "object", "additionalProperties": False, "properties": props}
        if schema.get("required"):
            body["required"] = schema["required"]
        else:   # `succeed:` or `succeed: {}`
            body = {"anyOf": [body, {"type": "null"}]}
        bodies[name] = body
    return bodies


def _condition_schema() -> dict:
    ref = {"$ref": "#/$defs/condition"}
    only = {k: {"propertyNames": {"enum": [k]}} for k in ("all", "any", "not")}
    return {
        "type": "object", "additionalProperties": False, "minProperties": 1,
        "description": "A comparison {key, op, value} or one of all / any (a list of conditions) / not.",
        "properties": {
            "key": {"type": "string", "description": "What to compare: nav.depth_m, vehicle.docked, "
                    "detection.panel.age_s, failure.last_reason, blackboard.<key>, ..."},
            "op": {"enum": ["==", "!=", "<", "<=", ">", ">=", "exists", "missing"],
                   "description": "Comparison (quote it in YAML); exists / missing for blackboard keys."},
            "value": {"description": "The value compared with (none for exists / missing)."},
            "all": {"type": "array", "items": ref, "minItems": 1, "description": "Every condition holds."},
            "any": {"type": "array", "items": ref, "minItems": 1, "description": "One condition holds."},
            "not": {**ref, "description": "The condition does not hold."},
        },
        "dependentRequired": {"key": ["op"], "op": ["key"], "value": ["key"]},
        "dependentSchemas": only,
    }


def mission_json_schema() -> dict:
    """The JSON Schema (2020-12) of mission and library files (see the module docstring)."""
    defs: dict[str, Any] = {}
    kinds: dict[str, dict] = {}
    for kind, body in _construct_bodies().items():
        kinds[kind] = {**body, "description": CONSTRUCT_DOCS[kind]}
    for name, body in _behaviour_bodies(defs).items():
        kinds[name] = {**body, "description": behaviour_doc(name),
                       "markdownDescription": behaviour_doc(name, markdown=True)}
    reason = {"type": "string", "pattern": REASON_PATTERN}
    common = {"name": {"type": "string"}, "phase": {"type": "string"},
              "on_failure": {"anyOf": [reason, {"type": "array", "items": reason}]}}
    common = {k: {**v, "description": COMMON_DOCS[k]} for k, v in common.items()}
    assert tuple(common) == COMMON_KEYS
    defs["node"] = {
        "type": "object",
        "description": "A node: exactly one behaviour or construct key, optionally with name, phase and "
                       "on_failure.",
        "additionalProperties": False,
        "properties": {**common, **kinds},
        "dependentSchemas": {kind: {"propertyNames": {"enum": [kind, *COMMON_KEYS]}} for kind in kinds},
        # Common keys only (or nothing): no kind. A misspelt kind fails the `if` and is only an unknown key.
        "if": {"propertyNames": {"enum": list(COMMON_KEYS)}},
        "then": {"required": [NO_KIND], "errorMessage": NO_KIND_MESSAGE},
    }
    defs["condition"] = _condition_schema()
    param_decl = {"type": "object", "additionalProperties": False, "required": ["type"],
                  "properties": {"type": {"enum": ["int", "float", "bool", "str", "list", "dict"],
                                          "description": "The parameter's type."},
                                 "default": {"description": "Value used when the parameter is not given."},
                                 "description": {"type": "string", "description": "What it is, with its "
                                                 "unit."}}}
    parameters = {"type": "object", "propertyNames": {"pattern": NAME_PATTERN},
                  "additionalProperties": param_decl,
                  "description": "Declared parameters: name -> {type, default, description}; referenced as "
                                 "$name."}
    subtree = {"type": "object", "additionalProperties": False, "required": ["tree"],
               "properties": {"description": {"type": "string", "description": "What the subtree does."},
                              "parameters": parameters,
                              "tree": {**node_ref(), "description": "The subtree's root node."}}}
    top = {
        "mission": {"type": "string", "pattern": NAME_PATTERN,
                    "description": "The mission's name (letters, digits, _). Makes the file a mission file."},
        "description": {"type": "string", "description": "What the mission (or library) does."},
        "parameters": parameters,
        "include": {"type": "array", "items": {"type": "string"},
                    "description": "Library files whose subtrees this file can call, relative to it."},
        "tree": {**node_ref(), "description": "The mission's root node."},
        "subtrees": {"type": "object", "propertyNames": {"pattern": NAME_PATTERN},
                     "additionalProperties": subtree,
                     "description": "Named subtrees: name -> {description, parameters, tree}; run with call. "
                                    "A file with subtrees and no mission is a library file."},
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "iauv mission or subtree library",
        "description": "An iauv mission file (mission, tree) or a library file (subtrees only).",
        "type": "object",
        "additionalProperties": False,
        "properties": top,
        "dependentRequired": {"tree": ["mission"], "parameters": ["mission"]},
        # A library file: subtrees and no mission. Everything else is a mission file.
        "if": {"required": ["subtrees"], "not": {"required": ["mission"]}},
        "else": {"required": ["mission", "tree"]},
        "$defs": defs,
    }
