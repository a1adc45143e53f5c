"""JSON Schemas of the log's own channels (``/iauv/tree``, ``/iauv/tick``, ``/iauv/truth``,
``/iauv/tree_state``), written into every log as the channels' ``jsonschema`` schemas.

Foxglove reads a channel's schema to list its fields (message-path completion in the Plot, State Transitions
and Raw Messages panels), so each schema names the fields a message has and what they mean; a field that
holds free-form data (the blackboard, a read's value) is described as an object without fixing its keys.

>>> sorted(TICK_SCHEMA["properties"])[:4]
['active_requests_after', 'blackboard', 'failures', 'faults']

The tree state's schema is made per mission (:func:`tree_state_schema`): one property per node, named by the
node's key (:func:`node_keys`) and titled with its path, whose value is one of :data:`STATUSES`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

STATUSES = ("INVALID", "RUNNING", "SUCCESS", "FAILURE")
_DRAFT = "https://json-schema.org/draft/2020-12/schema"
_NUMBER = {"type": "number"}
_VEC3 = {"type": "array", "items": _NUMBER, "minItems": 3, "maxItems": 3}
_FAILURE = {
    "type": "object",
    "properties": {
        "node": {"type": "string"},
        "reason": {"type": "string"},
        "message": {"type": "string"},
        "t_s": _NUMBER,
    },
}

TREE_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "iauv.tree",
    "type": "object",
    "description": "The mission's behaviour tree, once at the start of the log: the nodes in pre-order.",
    "properties": {
        "nodes": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "index": {
                        "type": "integer",
                        "description": "pre-order index, as in /iauv/tick status changes",
                    },
                    "name": {"type": "string"},
                    "path": {"type": "string", "description": "names from the root, slash-separated"},
                    "parent": {"type": ["integer", "null"]},
                    "class": {"type": "string", "description": "the behaviour's class"},
                    "phase": {
                        "type": ["string", "null"],
                        "description": "the phase this node marks, if any",
                    },
                    "source": {
                        "type": ["string", "null"],
                        "description": "file:line:col in the mission files",
                    },
                },
                "required": ["index", "name", "path", "parent"],
            },
        }
    },
    "required": ["nodes"],
}

TICK_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "iauv.tick",
    "type": "object",
    "description": "One segment of the run: a tick of the tree, a cleanup step after it ended, or the end. "
    "What replay serves and compares (docs/recording.md).",
    "properties": {
        "segment": {"type": "integer"},
        "kind": {"enum": ["tick", "cleanup", "end"]},
        "tick": {"type": ["integer", "null"]},
        "t_s": {**_NUMBER, "description": "mission time (s)"},
        "phase": {"type": ["string", "null"], "description": "the innermost running phase"},
        "status": {
            "type": "array",
            "description": "status changes since the previous segment",
            "items": {"type": "array", "prefixItems": [{"type": "integer"}, {"enum": list(STATUSES)}]},
        },
        "failures": {"type": "array", "items": _FAILURE, "description": "failures recorded in the segment"},
        "blackboard": {"type": "object", "description": "blackboard keys written, with their new values"},
        "outputs": {
            "type": "array",
            "description": "requests sent: [method, arguments]",
            "items": {"type": "array", "prefixItems": [{"type": "string"}, {}]},
        },
        "faults": {"type": "array", "items": {"type": "object"}, "description": "faults injected"},
        "reads": {
            "type": "object",
            "description": "what the tree read: key -> [[requests sent before, value]]; "
            "nav values have position_m, rpy_rad, velocity_mps, ...",
            "additionalProperties": {"type": "array", "items": {"type": "array"}},
        },
        "result": {
            "type": "object",
            "description": "(end only) the run's status and summary",
            "properties": {"status": {"type": ["string", "null"]}, "summary": {}},
        },
        "active_requests_after": {
            "type": "array",
            "items": {"type": "object"},
            "description": "(end only) motion requests still active after the safe stop",
        },
    },
    "required": ["segment", "kind", "t_s", "status", "outputs"],
}

TRUTH_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "iauv.truth",
    "type": "object",
    "description": "The simulator's true state (vehicle.truth()), for analysis only; never replayed.",
    "properties": {
        "segment": {"type": "integer"},
        "truth": {
            "type": "object",
            "properties": {
                "t_s": _NUMBER,
                "vehicle": {
                    "type": "object",
                    "properties": {
                        "position_m": _VEC3,
                        "rpy_rad": _VEC3,
                        "velocity_mps": _VEC3,
                        "angular_velocity_radps": _VEC3,
                    },
                },
                "panel": {"type": "object", "properties": {"position_m": _VEC3, "yaw_rad": _NUMBER}},
                "docked": {"type": "boolean"},
                "thrust_n": {"type": "array", "items": _NUMBER},
                "contact_wrench": {"type": "array", "items": _NUMBER},
                "navigation": {
                    "type": "object",
                    "properties": {"mapped": {"type": "boolean"}, "position_error_m": _VEC3},
                },
                "arm": {"type": "object"},
                "valve": {"type": "object"},
                "connector": {"type": "object"},
            },
        },
    },
    "required": ["segment", "truth"],
}

CHECK_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "iauv checkpoint",
    "description": "After each segment: the CRC-32 of every byte of the file before this message "
                   "(tools/logcheck.py), so that a log cut short is checked up to its last checkpoint.",
    "type": "object",
    "properties": {"offset": {"type": "integer", "minimum": 0}, "crc": {"type": "integer", "minimum": 0}},
    "required": ["offset", "crc"],
}

SCHEMAS: dict[str, dict[str, Any]] = {
    "/iauv/check": CHECK_SCHEMA,
    "/iauv/tree": TREE_SCHEMA,
    "/iauv/tick": TICK_SCHEMA,
    "/iauv/truth": TRUTH_SCHEMA,
}


def node_keys(tree: Sequence[Mapping[str, Any]]) -> list[str]:
    """A short identifier per node for message paths (``/iauv/tree_state.nodes.guard``): the node's name in
    lower case with every run of other characters replaced by ``_``; a repeated key gets ``_2``, ``_3``..."""
    keys: list[str] = []
    seen: dict[str, int] = {}
    for node in tree:
        base = re.sub(r"[^a-z0-9]+", "_", str(node["name"]).lower()).strip("_") or "node"
        if base[0].isdigit():
            base = "n" + base
        count = seen.get(base, 0) + 1
        seen[base] = count
        keys.append(base if count == 1 else f"{base}_{count}")
    return keys


def tree_state_schema(tree: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The schema of ``/iauv/tree_state`` for this tree: every node's status, by key, every tick."""
    keys = node_keys(tree)
    nodes = {
        key: {
            "enum": list(STATUSES),
            "title": node["path"],
            "description": f"{node.get('class') or 'node'}"
            + (f", phase {node['phase']}" if node.get("phase") else "")
            + (f", {node['source']}" if node.get("source") else ""),
        }
        for key, node in zip(keys, tree, strict=True)
    }
    return {
        "$schema": _DRAFT,
        "title": "iauv.tree_state",
        "type": "object",
        "description": "The status of every node of the tree after each tick (and at the end of the run).",
        "properties": {
            "t_s": {**_NUMBER, "description": "mission time (s)"},
            "tick": {"type": ["integer", "null"]},
            "phase": {"type": ["string", "null"], "description": "the innermost running phase"},
            "nodes": {
                "type": "object",
                "properties": nodes,
                "required": keys,
                "additionalProperties": False,
            },
        },
        "required": ["t_s", "tick", "phase", "nodes"],
    }
