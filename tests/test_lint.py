"""The code passes ``ruff check`` with the project's configuration (``[tool.ruff]`` in pyproject.toml).

Run as a test so that the README's one test command (``python -m pytest``), which ``.ci/run`` runs
exactly, also runs the linter: a lint error fails the suite like any other defect. ruff is in the
``test`` extra, so it is there wherever the suite is.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_check_passes_on_the_whole_repository():
    done = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "."], cwd=ROOT,
                          capture_output=True, text=True, check=False, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "All checks passed" in done.stdout
