"""The tree in the terminal: coloured statuses, updating in place while a run ticks (``rich``).

::

    iauv run missions/dock.yaml              # in a terminal: the live tree on stderr
    iauv run missions/dock.yaml | cat        # not a terminal (or --quiet): the progress lines as before
    iauv show missions/dock.yaml --log run.mcap --at 14.5

:class:`LiveTree` is a runner observer: at most four times a second of wall time (and at the end) it
redraws, with ``rich``'s ``Live`` display, a header (mission time, tick, phase) and the tree drawn by
:func:`iauv.executive.display.text_tree`, each node's status in its colour. To stay within a screen the
tree is folded: the children of the root and of every running node are shown, other subtrees are one line
ending in ``(+N)`` for their N hidden nodes. :func:`status_lines` colours a whole drawing for
``iauv show --at``. ``rich`` is used because it is the well-kept library for this (terminal detection,
colour support, in-place redraw without flicker, Windows terminals), not hand-written ANSI codes.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, TextIO

from rich.console import Console, Group
from rich.live import Live
from rich.text import Text

from iauv.executive.display import TreeLine, describe_nodes, preorder, text_tree

STYLES = {"INVALID": "dim", "RUNNING": "bold yellow", "SUCCESS": "green", "FAILURE": "bold red",
          "HALTED": "magenta"}


def coloured(line: TreeLine, hidden: int = 0, *, crop: bool = False) -> Text:
    """One drawing line with its status in colour (``[STATUS]`` kept, so it reads without colour too);
    ``crop``: one screen line, cut with an ellipsis (the live display)."""
    out = Text(line.prefix, style="dim", no_wrap=True, overflow="ellipsis" if crop else "ignore")
    style = STYLES.get(line.status or "", "")
    out.append(line.text, style="" if line.status in (None, "INVALID") else style)
    if hidden:
        out.append(f" (+{hidden})", style="dim")
    if line.status:
        out.append(f"  [{line.status}]", style=style)
    return out


def status_lines(lines: Sequence[TreeLine]) -> Group:
    return Group(*(coloured(line) for line in lines))


class LiveTree:
    """The runner observer that redraws the tree in place (see the module docstring)."""

    def __init__(self, runner: Any, stream: TextIO, *, refresh_hz: float = 4.0) -> None:
        self.runner = runner
        self.console = Console(file=stream)
        self.nodes = preorder(runner.root)
        self.entries = describe_nodes(runner.tree)
        self.children: list[list[int]] = [[] for _ in self.nodes]
        for entry in self.entries:
            if entry["parent"] is not None:
                self.children[entry["parent"]].append(entry["index"])
        self.size = [1] * len(self.nodes)
        for i in reversed(range(len(self.nodes))):
            self.size[i] = 1 + sum(self.size[c] for c in self.children[i])
        self.period_s = 1.0 / refresh_hz
        self._next_s = 0.0
        self._live = Live(console=self.console, auto_refresh=False, transient=False,
                          vertical_overflow="crop")
        self._started = False
        self._info: Any = None

    def __call__(self, info: Any) -> None:
        self._info = info
        now = time.perf_counter()
        if now < self._next_s:
            return
        self._next_s = now + self.period_s
        if not self._started:
            self._live.start()
            self._started = True
        self._live.update(self.render(info), refresh=True)

    def render(self, info: Any, ended: str | None = None) -> Group:
        statuses = [n.status.name for n in self.nodes]
        lines = text_tree(self.runner.tree, "unicode", statuses, self.entries)
        shown, out = set(), []
        for line in lines:
            parent = self.entries[line.index]["parent"]
            if parent is not None and (parent not in shown or not self._open(parent, statuses)):
                continue
            shown.add(line.index)
            hidden = self.size[line.index] - 1 if not self._open(line.index, statuses) else 0
            out.append(coloured(line, hidden, crop=True))
        t_s = info.t_s if info is not None else 0.0
        head = Text(f"[{t_s:7.1f} s] mission {self.runner.mission.name}  tick {self.runner.ticks}  "
                    f"phase {(info.phase if info is not None else None) or '-'}", style="bold")
        if ended:
            head.append(f"  {ended}", style=STYLES.get(ended, "bold"))
        return Group(head, *out)

    def _open(self, i: int, statuses: Sequence[str]) -> bool:
        return i == 0 or statuses[i] == "RUNNING"

    def finish(self, result: Any) -> None:
        """Draw the last state with the run's result, and leave the display."""
        status = getattr(result, "status", None) or "ERROR"
        if not self._started:
            self._live.start()
            self._started = True
        self._live.update(self.render(self._info, ended=status), refresh=True)
        self._live.stop()
        last = result.report.last_failure if getattr(result, "report", None) is not None else None
        if status != "SUCCESS" and last is not None:
            name = self.runner.mission.name
            self.console.print(f"mission {name}: {status} ({last.reason}: {last.message})", highlight=False,
                               markup=False)
