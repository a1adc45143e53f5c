"""Every YAML snippet in docs/ is valid: a whole mission or scenario as written, a fragment (a node,
``parameters:``, ``subtrees:``, a list of faults) inside the smallest mission or scenario that holds it.
A mission snippet is read as if it sat beside the bundled missions, so ``include: [lib/docking.yaml]``
resolves; a ``call`` of a subtree the snippet does not define gets a stand-in subtree."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from iauv.executive.loader import BUNDLED_DIR, parse_mission
from iauv.vehicles.stub.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_KEYS = re.compile(r"^(name|seed|start|currents|sensors|panel|faults):", re.M)


def snippets() -> list[tuple[str, str]]:
    found = []
    for doc in sorted((ROOT / "docs").glob("*.md")):
        text = doc.read_text(encoding="utf-8")
        for match in re.finditer(r"^( *)```yaml\n(.*?)^\1```", text, re.S | re.M):
            line = text[: match.start()].count("\n") + 2
            found.append((f"{doc.name}:{line}", textwrap.dedent(match.group(2))))
    return found


def stand_ins(text: str) -> str:
    if "include:" in text:
        return ""        # the called subtrees come from the included files
    defined = set(re.findall(r"^  ([A-Za-z_]\w*):\n    (?:description|parameters|tree)", text, re.M))
    called = set(re.findall(r"subtree: *([A-Za-z_]\w*)", text)) - defined
    return "".join(f"  {name}:\n    tree: {{succeed: }}\n" for name in sorted(called))


def as_document(text: str) -> tuple[str, str]:
    """('mission' | 'scenario', the YAML text to load)."""
    if re.search(r"^mission:", text, re.M):
        extra = stand_ins(text)
        return "mission", text + (f"subtrees:\n{extra}" if extra and "subtrees:" not in text else "")
    if text.lstrip().startswith("- kind:"):
        return "scenario", "name: doc\nfaults:\n" + textwrap.indent(text, "  ")
    if SCENARIO_KEYS.search(text) and not re.search(r"^(tree|subtrees|parameters):", text, re.M):
        return "scenario", ("" if re.search(r"^name:", text, re.M) else "name: doc\n") + text
    top = set(re.findall(r"^([A-Za-z_]\w*):", text, re.M))
    if top & {"parameters", "subtrees", "tree"}:
        body = text if "tree" in top else text + "tree: {succeed: }\n"
        extra = stand_ins(text)
        if extra:
            body = body.replace("subtrees:\n", "subtrees:\n" + extra, 1) if "subtrees" in top \
                else body + "subtrees:\n" + extra
        return "mission", "mission: doc\n" + body
    extra = stand_ins(text)
    return "mission", ("mission: doc\n" + (f"subtrees:\n{extra}" if extra else "") + "tree:\n"
                       + textwrap.indent(text, "  "))


SNIPPETS = snippets()


def test_the_docs_have_yaml_snippets_to_check():
    assert len(SNIPPETS) >= 10


@pytest.mark.parametrize(("where", "text"), SNIPPETS, ids=[w for w, _ in SNIPPETS])
def test_every_yaml_snippet_in_the_docs_is_valid(where, text):
    kind, document = as_document(text)
    if kind == "mission":
        mission = parse_mission(document, BUNDLED_DIR / f"doc-{where.replace(':', '-')}.yaml")
        assert sum(1 for _ in mission.tree.walk()) >= 1
    else:
        scenario = parse_scenario(document, where)
        assert scenario.name
