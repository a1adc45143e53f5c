"""The examples in the modules' docstrings run, and give what they show: a docstring's example is the first
code a reader copies, so it is tested like any other (they had drifted: bare import names from before the
``iauv.*`` namespace, a physics step changed since)."""

from __future__ import annotations

import doctest
import importlib
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def modules_with_examples() -> list[str]:
    """The installed modules (pyproject.toml's packages and their folders) whose source shows an example."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    names = []
    for package, folder in config["package-dir"].items():
        for source in sorted((ROOT / folder).glob("*.py")):
            if ">>> " in source.read_text(encoding="utf-8"):
                names.append(package if source.stem == "__init__" else f"{package}.{source.stem}")
    return sorted(names)


MODULES = modules_with_examples()


def test_the_modules_with_examples_are_found():
    assert "iauv.controllers.allocation" in MODULES and "iauv.vehicles.stub.world" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_the_docstring_examples_give_what_they_show(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS, report=False)
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} fail"
