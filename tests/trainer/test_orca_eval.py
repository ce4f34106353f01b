"""`swarmnav-eval --policy orca` and `swarmnav-tables --orca`, with ORCA's flags."""

from __future__ import annotations

import json

import pytest
from swarmnav_trainer.cli import eval as eval_cli
from swarmnav_trainer.cli import tables


def orca_row(capsys, *flags: str) -> dict:
    args = ["--policy", "orca", "--agents", "40", "--trials", "60", "--json", *flags]
    assert eval_cli.main(args) == 0
    (row,) = json.loads(capsys.readouterr().out)["results"]
    return row


def test_eval_runs_orca_and_its_flags_change_it(capsys):
    default = orca_row(capsys)
    assert default["trials"] == 60 and default["success_rate"] > 0.9
    blind = orca_row(capsys, "--orca-max-neighbours", "1", "--orca-time-horizon", "1")
    assert blind != default


FLAGS = ["--orca-neighbour-distance", "--orca-time-horizon", "--orca-max-neighbours"]


@pytest.mark.parametrize("flag", FLAGS)
def test_eval_refuses_a_bad_orca_flag(flag, capsys):
    with pytest.raises(SystemExit):
        eval_cli.main(["--policy", "orca", flag, "0"])
    assert flag in capsys.readouterr().err


@pytest.mark.parametrize("value", ["-1e-4", "nan"])
def test_eval_refuses_a_bad_orca_perturbation(value, capsys):
    with pytest.raises(SystemExit):
        eval_cli.main(["--policy", "orca", "--orca-perturbation", value])
    assert "--orca-perturbation" in capsys.readouterr().err


def test_tables_name_an_orca_row_after_a_perturbation_not_the_default(tmp_path, capsys):
    out = tmp_path / "tables.json"
    flags = ["--orca", "--orca-perturbation", "0", "--scenario", "four_wall", "--trials", "5"]
    assert tables.main([*flags, "--json", str(out)]) == 0
    assert set(json.loads(out.read_text())["four_wall"]) >= {"orca, perturbation 0"}


def test_tables_put_orca_beside_the_papers_rows(tmp_path, capsys):
    out = tmp_path / "tables.json"
    assert tables.main(["--orca", "--scenario", "four_wall", "--trials", "10", "--json", str(out)]) == 0
    assert "| 30 | **ours: orca** |" in capsys.readouterr().out
    assert json.loads(out.read_text())["four_wall"]["orca"]["30"]["trials"] == 10


def test_eval_renders_an_orca_episode(tmp_path, capsys):
    path = tmp_path / "orca.png"
    args = ["--policy", "orca", "--agents", "10", "--render", str(path), "--render-steps", "5"]
    assert eval_cli.main(args) == 0
    assert path.stat().st_size > 0
