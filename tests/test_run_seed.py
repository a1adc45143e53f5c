"""The seed of a run: the command line's explicit ``--seed`` wins, else the scenario's ``seed:``, else 0."""

from __future__ import annotations

import json

import pytest

from iauv.tools.cli import main


@pytest.mark.parametrize(("argv", "expected"), [([], 5), (["--seed", "3"], 3), (["--seed", "0"], 0)])
def test_the_explicit_seed_wins_else_the_scenarios(argv, expected, tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: seeded\nseed: 5\n", encoding="utf-8")
    code = main(["run", "missions/dock.yaml", "--scenario", str(scenario), "--perception", "model",
                 "--timeout-s", "1", "--quiet", "--json", "-", *argv])
    assert code in (0, 1)
    assert json.loads(capsys.readouterr().out)["seed"] == expected


def test_without_a_scenario_seed_the_seed_is_0(tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: unseeded\n", encoding="utf-8")
    main(["run", "missions/dock.yaml", "--scenario", str(scenario), "--perception", "model",
          "--timeout-s", "1", "--quiet", "--json", "-"])
    assert json.loads(capsys.readouterr().out)["seed"] == 0
