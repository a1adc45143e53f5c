"""The installed package: only ``iauv`` at the top of site-packages, usable from any folder, and its import
graph following the layer order of docs/architecture.md (import-linter's contracts in pyproject.toml) with
no cycle between its subpackages.

The package is installed (not editable) from a copy of the sources into a temporary folder, so the checks
see exactly what ``pip install .`` gives a user, and nothing is written into the checkout.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"

# Package-level edges and cycles, computed with grimp (import-linter's graph library) in the installed copy.
_CYCLES = r"""
import itertools, sys
import grimp

graph = grimp.build_graph("iauv")

def package(module):
    parts = module.split(".")
    if parts[:3] == ["iauv", "vehicles", "stub"]:
        return "iauv.vehicles.stub"
    if len(parts) > 2 or (len(parts) == 2 and graph.find_children(module)):
        return ".".join(parts[:2])
    return "iauv"                       # the core: iauv's own modules

edges = set()
for module in graph.modules:
    if module == "iauv.__main__":       # the entry point of `python -m iauv`: imported by nothing
        continue
    for imported in graph.find_modules_directly_imported_by(module):
        a, b = package(module), package(imported)
        if a != b:
            edges.add((a, b))
nodes = sorted({n for e in edges for n in e})
reach = {n: {b for a, b in edges if a == n} for n in nodes}
changed = True
while changed:
    changed = False
    for n in nodes:
        more = set().union(*(reach[m] for m in reach[n])) - reach[n] if reach[n] else set()
        if more:
            reach[n] |= more
            changed = True
cycles = sorted({tuple(sorted((a, b))) for a in nodes for b in reach[a] if a != b and a in reach[b]})
print(len(nodes), "packages", len(edges), "edges")
for a, b in cycles:
    print("cycle:", a, "<->", b)
sys.exit(1 if cycles else 0)
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``pip install .`` (not editable, no dependencies) of a copy of the sources; returns the target."""
    tmp = tmp_path_factory.mktemp("installed")
    src, site = tmp / "src", tmp / "site"
    config = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))
    folders = {path.split("/")[0] for path in config["tool"]["setuptools"]["package-dir"].values()}
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    for folder in sorted(folders):
        shutil.copytree(ROOT / folder, src / folder, ignore=ignore)
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site),
                    str(src)], check=True, capture_output=True, text=True)
    return site


def _python(site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600, check=False)


def test_only_iauv_is_installed_at_the_top_of_site_packages(installed):
    top = {p.name for p in installed.iterdir() if not p.name.endswith(".dist-info") and p.name != "bin"}
    assert top == {"iauv"}


def test_the_installed_package_runs_the_installed_dock_mission_from_another_folder(installed, tmp_path):
    mission = installed / "iauv" / "missions" / "dock.yaml"
    done = _python(installed, "-m", "iauv", "run", str(mission), "--perception", "model", "--quiet",
                   "--json", "-", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert '"status": "SUCCESS"' in done.stdout
    bare = _python(installed, "-c", "import executive", cwd=tmp_path)
    assert bare.returncode != 0 and "No module named 'executive'" in bare.stderr


def test_a_folder_imported_by_its_bare_name_from_a_checkout_refuses_to_load(tmp_path):
    done = _python(ROOT, "-c", "import behaviours", cwd=ROOT)
    assert done.returncode != 0 and "import iauv.behaviours, not behaviours" in done.stderr


def test_the_installed_import_graph_keeps_the_layer_contracts(installed):
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or "lint-imports"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(installed)
    done = subprocess.run([lint, "--config", str(PYPROJECT), "--no-cache"], cwd=installed.parent, env=env,
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 broken" in done.stdout


def test_no_two_subpackages_of_the_installed_package_import_each_other(installed):
    done = _python(installed, "-c", _CYCLES, cwd=installed.parent)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "packages" in done.stdout
