"""Draw a mission tree: ASCII or Unicode text (py-trees' own renderers), Graphviz dot text, or SVG.

The SVG is laid out here (no Graphviz needed): a tidy layered tree in which every leaf takes the next slot
from left to right and every parent is centred over its first and last child, so subtrees never overlap
and the drawing reads top-down like the mission file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from html import escape

import numpy as np
import py_trees
from py_trees.behaviour import Behaviour

from iauv.behaviours.base import MissionContext
from iauv.behaviours.record import RunReport
from iauv.executive.builder import BuiltTree, build_tree
from iauv.executive.model import Mission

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


def render(mission: Mission, fmt: str) -> str:
    if fmt not in FORMATS:
        raise ValueError(f"unknown format '{fmt}'; expected one of {', '.join(FORMATS)}")
    built = build_for_display(mission)
    if fmt == "ascii":
        return py_trees.display.ascii_tree(built.root)
    if fmt == "unicode":
        return py_trees.display.unicode_tree(built.root)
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


@dataclass
class _Box:
    node: Behaviour
    lines: tuple[str, str]
    depth: int
    x: float = 0.0
    children: list[_Box] = field(default_factory=list)


CHAR_W, LINE_H, PAD, GAP_X, GAP_Y = 7.0, 15.0, 8.0, 16.0, 46.0


def to_svg(built: BuiltTree, title: str) -> str:
    def make(node: Behaviour, depth: int) -> _Box:
        box = _Box(node, _label(built, node), depth)
        box.children = [make(c, depth + 1) for c in node.children]
        return box

    root = make(built.root, 0)
    boxes = list(_walk(root))
    width = max(max(len(line) for line in b.lines) for b in boxes) * CHAR_W + 2 * PAD
    height = 2 * LINE_H + PAD
    slot = width + GAP_X
    next_slot = [0]

    def place(box: _Box) -> None:
        if not box.children:
            box.x = next_slot[0] * slot + slot / 2
            next_slot[0] += 1
            return
        for child in box.children:
            place(child)
        box.x = (box.children[0].x + box.children[-1].x) / 2

    place(root)
    depth = max(b.depth for b in boxes)
    total_w = next_slot[0] * slot + GAP_X
    total_h = (depth + 1) * (height + GAP_Y) + 30
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{total_w:.0f}" height="{total_h:.0f}" '
        f'viewBox="0 0 {total_w:.0f} {total_h:.0f}" font-family="Helvetica, Arial, sans-serif" '
        f'font-size="11">',
        f"<title>{escape(title)}</title>",
        f'<text x="{GAP_X}" y="18" font-size="14" font-weight="bold">{escape(title)}</text>',
    ]

    def top(box: _Box) -> float:
        return 30 + box.depth * (height + GAP_Y)

    for box in boxes:
        for child in box.children:
            out.append(
                f'<line x1="{box.x:.1f}" y1="{top(box) + height:.1f}" x2="{child.x:.1f}" '
                f'y2="{top(child):.1f}" stroke="#555" stroke-width="1"/>'
            )
    for box in boxes:
        x0, y0 = box.x - width / 2, top(box)
        out.append(
            f'<g><rect x="{x0:.1f}" y="{y0:.1f}" width="{width:.1f}" height="{height:.1f}" rx="6" '
            f'fill="{_colour(built, box.node)}" stroke="#333"/>'
        )
        out.append(
            f'<text x="{box.x:.1f}" y="{y0 + PAD / 2 + LINE_H - 3:.1f}" text-anchor="middle" '
            f'font-weight="bold">{escape(box.lines[0])}</text>'
        )
        if box.lines[1]:
            out.append(
                f'<text x="{box.x:.1f}" y="{y0 + PAD / 2 + 2 * LINE_H - 3:.1f}" text-anchor="middle" '
                f'fill="#333">{escape(box.lines[1])}</text>'
            )
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _walk(box: _Box):
    yield box
    for child in box.children:
        yield from _walk(child)


def _preorder(node: Behaviour):
    yield node
    for child in node.children:
        yield from _preorder(child)
