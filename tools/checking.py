"""``iauv check``: what kind of file a path holds, and every problem of it, as one line each.

A file is checked as what its content says it is: a *mission* (``mission:`` / ``tree:``), a *library*
(``subtrees:`` only) or a *scenario* (``name:`` and none of those); ``iauv check --scenario F`` says so
explicitly. A mission or library reports the problems of separate branches of its tree together, up to
:data:`iauv.limits.MAX_REPORTED_ERRORS`; a scenario reports every problem of its fields and of its faults'
``params`` together, up to the same limit. A scenario is validated and then given to the stub vehicle,
which checks what only the world can (the start pose inside the tank, the thruster named by a failure),
with the scenario's own seed (or 0): a start distribution partly outside the tank may pass for one seed.

    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "s.yaml"
    >>> _ = path.write_text("name: calm\\n")
    >>> check_path(path)
    "ok (scenario 'calm', 0 faults)"
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from iauv.errors import InputError, MissionError, ScenarioError, SeveralErrors
from iauv.executive.loader import check_file
from iauv.tools.simulated import make_stub_vehicle
from iauv.vehicles.stub.scenario import ScenarioErrors, ScenarioFile, load_scenario, scenario_problems
from iauv.yamlsrc import load_yaml


def kind_of(path: str | Path) -> str:
    """'mission', 'library' or 'scenario', from the file's top-level keys."""
    return _kind(load_yaml(path, error=InputError).data)


def _kind(data: Any) -> str:
    if "mission" in data or "tree" in data:
        return "mission"
    if "subtrees" in data or "include" in data:
        return "library"
    if "name" in data:
        return "scenario"
    return "mission"          # the mission checks then say what is missing


def check_scenario(path: str | Path) -> str:
    found = scenario_problems(path)
    if found:
        raise ScenarioErrors(found)
    scenario = load_scenario(path)
    make_stub_vehicle(scenario.seed or 0, scenario, perception="model")
    return f"ok (scenario '{scenario.name}', {len(scenario.faults)} faults)"


def check_path(path: str | Path, *, scenario: bool = False) -> str:
    """Check one file; return its one-line description, or raise the InputError(s) found."""
    if scenario:
        return check_scenario(path)
    doc = load_yaml(path, error=InputError)     # parsed once for a mission or library
    if _kind(doc.data) == "scenario":
        return check_scenario(path)
    return check_file(path, doc=doc)


def errors_of(exc: InputError) -> list[InputError]:
    """Every problem an error stands for (a :class:`iauv.errors.SeveralErrors` holds several)."""
    return list(exc.errors) if isinstance(exc, SeveralErrors) else [exc]


def scenario_json_schema() -> dict:
    """The JSON Schema (2020-12) of scenario files, from their pydantic model."""
    schema = ScenarioFile.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "iauv scenario"
    return schema


__all__ = ["MissionError", "ScenarioError", "check_path", "check_scenario", "errors_of", "kind_of",
           "scenario_json_schema"]
