"""Draw a mission tree: ASCII or Unicode text, Graphviz dot text, or SVG; and describe its nodes.

Every drawing labels each node with what a reader of the mission file needs: its name, its kind
(``sequence``, ``guard``, the behaviour's name...), its ``phase:``, its parameters (``force_n=35``), a
decorator's options (``attempts=3``), a guard's or condition's condition and the failure reason it
records (``detection.panel.age_s < 2.0 else PANEL_LOST``), and the role of a ``try``'s two children
(``body:`` and ``cleanup:``). :func:`describe_nodes` gives the same as plain data, one entry per node in
pre-order (the order of the recorder's ``/iauv/tree`` message and of the monitor's page).

The text drawings (:func:`text_tree`) can carry a status per node (``iauv show MISSION --log LOG --at T``);
``ascii`` draws the branches with ``|--`` and ``` `-- ```, ``unicode`` with box-drawing characters.

The SVG is laid out here (no Graphviz needed) as an outline: one row per node in pre-order, each child
indented under its parent and joined to it by an elbow, so the drawing of any tree is as wide as its
deepest label (the bundled TRITON mission, 67 nodes, is about 1,100 px wide) and reads top-down
like the mission file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from html import escape
from typing import Any

import numpy as np
from py_trees.behaviour import Behaviour

from iauv.behaviours.base import MissionContext
from iauv.behaviours.record import RunReport
from iauv.executive.builder import BuiltTree, build_tree
from iauv.executive.conditions import describe as describe_condition
from iauv.executive.model import Mission
from iauv.executive.report import json_safe

FORMATS = ("ascii", "unicode", "dot", "svg")

# Fill colours by node family (this project's choice, in the spirit of py-trees' dot colours).
_COLOURS = {
    "sequence": "#f4a582",
    "reactive_sequence": "#f4a582",
    "selector": "#92c5de",
    "reactive_selector": "#92c5de",
    "parallel": "#fddbc7",
    "try": "#d1e5f0",
    "condition": "#e0e0e0",
}
_DECORATOR_COLOUR = "#fff7bc"
_BEHAVIOUR_COLOUR = "#b8e186"


def build_for_display(mission: Mission) -> BuiltTree:
    """Build the tree without a vehicle (behaviours must not use the vehicle in ``__init__``)."""
    context = MissionContext(vehicle=None, rng=np.random.default_rng(0), report=RunReport())
    built = build_tree(mission, context)
    context.release_blackboard()
    return built


def render(mission: Mission, fmt: str, statuses: list[str | None] | None = None) -> str:
    """The drawing of ``mission`` in ``fmt``; ``statuses`` (one per node in pre-order) marks the text ones."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown format '{fmt}'; expected one of {', '.join(FORMATS)}")
    built = build_for_display(mission)
    if fmt in ("ascii", "unicode"):
        return "".join(line.plain() + "\n" for line in text_tree(built, fmt, statuses))
    if fmt == "dot":
        return to_dot(built, mission.name)
    return to_svg(built, mission.name)


def _kind(built: BuiltTree, node: Behaviour) -> str:
    spec = built.sources.get(id(node))
    if spec is None:
        return "on_failure"  # the gate the builder adds in front of a recovery branch
    return spec.behaviour or spec.kind


def _label(built: BuiltTree, node: Behaviour) -> tuple[str, str]:
    """Two lines: the node's name, and its kind (and phase)."""
    spec = built.sources.get(id(node))
    kind = _kind(built, node)
    second = kind if node.name != kind else ""
    if spec is not None and spec.phase:
        second = f"{second} [phase {spec.phase}]".strip()
    return node.name, second


def _colour(built: BuiltTree, node: Behaviour) -> str:
    kind = _kind(built, node)
    if kind in _COLOURS:
        return _COLOURS[kind]
    spec = built.sources.get(id(node))
    if spec is None or spec.behaviour is None:
        return _DECORATOR_COLOUR
    return _BEHAVIOUR_COLOUR


def to_dot(built: BuiltTree, title: str) -> str:
    lines = [
        f'digraph "{_dot_escape(title)}" {{',
        "  graph [rankdir=TB, ordering=out];",
        '  node [shape=box, style="rounded,filled", fontname="Helvetica", fontsize=11];',
    ]
    ids: dict[int, str] = {}
    for index, node in enumerate(_preorder(built.root)):
        ids[id(node)] = f"n{index}"
    for node in _preorder(built.root):
        name, second = _label(built, node)
        label = _dot_escape(name) + (f"\\n{_dot_escape(second)}" if second else "")
        lines.append(f'  {ids[id(node)]} [label="{label}", fillcolor="{_colour(built, node)}"];')
    for node in _preorder(built.root):
        for child in node.children:
            lines.append(f"  {ids[id(node)]} -> {ids[id(child)]};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _dot_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


# -- node descriptions ------------------------------------------------------------------------------


def preorder(node: Behaviour) -> list[Behaviour]:
    """The nodes of the tree under ``node`` in pre-order (parents before children, in file order)."""
    return list(_preorder(node))


def describe_nodes(built: BuiltTree) -> list[dict[str, Any]]:
    """One entry per node in pre-order: ``index``, ``parent``, ``depth``, ``name``, ``kind``, ``phase``,
    ``role`` (``body``/``cleanup`` under a ``try``, else None), ``params`` (a behaviour's parameters, a
    decorator's options), ``condition`` and ``reason`` (guards and conditions), ``on_failure``."""
    nodes = preorder(built.root)
    index = {id(n): i for i, n in enumerate(nodes)}
    out: list[dict[str, Any]] = []
    for i, node in enumerate(nodes):
        spec = built.sources.get(id(node))
        parent = node.parent if node.parent is not None and id(node.parent) in index else None
        parent_spec = built.sources.get(id(parent)) if parent is not None else None
        role = None
        if parent_spec is not None and parent_spec.kind == "try":
            role = "body" if parent.children[0] is node else "cleanup"
        params: dict[str, Any] = {}
        condition = reason = None
        on_failure: list[str] = []
        if spec is not None:
            if spec.params is not None:    # (an optional parameter left unset is not shown)
                params = json_safe({k: v for k, v in spec.params.model_dump().items() if v is not None})
            else:
                params = json_safe({k: v for k, v in spec.options.items()
                                    if k not in ("reason", "message") and v is not None})
            if spec.condition is not None:
                condition = describe_condition(spec.condition)
            if spec.kind == "guard":
                reason = spec.options.get("reason")
            on_failure = list(spec.on_failure)
        elif node.name.startswith("on "):     # the gate in front of a recovery branch
            on_failure = node.name[3:].split(" | ")
        out.append({"index": i, "parent": index[id(parent)] if parent is not None else None,
                    "depth": 0 if parent is None else out[index[id(parent)]]["depth"] + 1,
                    "name": node.name, "kind": _kind(built, node), "phase": spec.phase if spec else None,
                    "role": role, "params": params, "condition": condition, "reason": reason,
                    "on_failure": on_failure})
    return out


def node_text(entry: dict[str, Any]) -> str:
    """One line for a node: ``body: Home the vehicle  home  [phase Homing]  speed_mps=0.2``."""
    parts = [f"{entry['role']}: {entry['name']}" if entry["role"] else entry["name"]]
    if entry["kind"] != entry["name"]:
        parts.append(entry["kind"])
    if entry["phase"]:
        parts.append(f"[phase {entry['phase']}]")
    if entry["condition"]:
        parts.append(entry["condition"] + (f" else {entry['reason']}" if entry["reason"] else ""))
    if entry["params"]:
        parts.append(" ".join(f"{k}={_value_text(v)}" for k, v in entry["params"].items()))
    return "  ".join(parts)


def _value_text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(",", ":"))


# -- text ---------------------------------------------------------------------------------------------

_BRANCHES = {"ascii": ("|-- ", "`-- ", "|   ", "    "), "unicode": ("├── ", "└── ", "│   ", "    ")}


@dataclass(frozen=True)
class TreeLine:
    """One line of a text drawing: the branch characters, the node's text, its status (or None)."""

    index: int
    prefix: str
    text: str
    status: str | None = None

    def plain(self) -> str:
        status = f"  [{self.status}]" if self.status else ""
        return f"{self.prefix}{self.text}{status}"


def text_tree(built: BuiltTree, charset: str = "unicode", statuses: list[str | None] | None = None,
              entries: list[dict[str, Any]] | None = None) -> list[TreeLine]:
    """The tree as text lines in pre-order, ``charset`` ``ascii`` or ``unicode``."""
    tee, last, bar, blank = _BRANCHES[charset]
    entries = entries or describe_nodes(built)
    children: dict[int | None, list[int]] = {}
    for entry in entries:
        children.setdefault(entry["parent"], []).append(entry["index"])
    lines: list[TreeLine] = []

    def walk(i: int, lead: str, branch: str) -> None:
        status = statuses[i] if statuses is not None and i < len(statuses) else None
        lines.append(TreeLine(i, lead + branch, node_text(entries[i]), status))
        kids = children.get(i, [])
        inner = lead + ("" if not branch else (bar if branch == tee else blank))
        for k, child in enumerate(kids):
            walk(child, inner, last if k == len(kids) - 1 else tee)

    for root in children.get(None, []):
        walk(root, "", "")
    return lines


# -- SVG ----------------------------------------------------------------------------------------------

CHAR_W, LINE_H, PAD, INDENT, GAP_Y, TOP = 6.6, 15.0, 6.0, 22.0, 6.0, 34.0


def to_svg(built: BuiltTree, title: str) -> str:
    entries = describe_nodes(built)
    nodes = preorder(built.root)
    rows = []
    y = TOP
    for entry, node in zip(entries, nodes, strict=True):
        first = (f"{entry['role']}: " if entry["role"] else "") + entry["name"]
        second = "  ".join(part for part in (
            entry["kind"] if entry["kind"] != entry["name"] else "",
            f"[phase {entry['phase']}]" if entry["phase"] else "",
            (entry["condition"] + (f" else {entry['reason']}" if entry["reason"] else ""))
            if entry["condition"] else "") if part)
        third = " ".join(f"{k}={_value_text(v)}" for k, v in entry["params"].items())
        text = [line for line in (first, second, third) if line]
        width = max(len(first) * CHAR_W * 1.15, *(len(line) * CHAR_W for line in text)) + 2 * PAD  # bold
        height = len(text) * LINE_H + PAD
        x = PAD + entry["depth"] * INDENT
        rows.append((entry, node, text, x, y, width, height))
        y += height + GAP_Y
    total_w = max(r[3] + r[5] for r in rows) + PAD
    total_h = y + PAD
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{total_w:.0f}" height="{total_h:.0f}" '
        f'viewBox="0 0 {total_w:.0f} {total_h:.0f}" font-family="Helvetica, Arial, sans-serif" '
        f'font-size="11">',
        f"<title>{escape(title)}</title>",
        f'<text x="{PAD}" y="20" font-size="14" font-weight="bold">{escape(title)}</text>',
    ]
    for entry, _node, _text, x, y0, _w, h in rows:     # elbows from the parent's left edge
        if entry["parent"] is None:
            continue
        _pe, _pn, _pt, px, py, _pw, ph = rows[entry["parent"]]
        sx = px + INDENT / 2
        out.append(f'<path class="edge" d="M {sx:.1f} {py + ph:.1f} V {y0 + h / 2:.1f} H {x:.1f}" '
                   f'fill="none" stroke="#555" stroke-width="1"/>')
    for _entry, node, text, x, y0, w, h in rows:
        out.append(f'<g><rect x="{x:.1f}" y="{y0:.1f}" width="{w:.1f}" height="{h:.1f}" rx="5" '
                   f'fill="{_colour(built, node)}" stroke="#333"/>')
        for k, line in enumerate(text):
            weight = ' font-weight="bold"' if k == 0 else ' fill="#333"'
            out.append(f'<text x="{x + PAD:.1f}" y="{y0 + PAD / 2 + (k + 1) * LINE_H - 3:.1f}"{weight}>'
                       f"{escape(line)}</text>")
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _preorder(node: Behaviour):
    yield node
    for child in node.children:
        yield from _preorder(child)
