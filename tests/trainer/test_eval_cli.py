"""`swarmnav-eval`: built-in policies and checkpoints through the paper's protocol."""

from __future__ import annotations

import json

import pytest
from swarmnav_trainer.cli import eval as eval_cli
from swarmnav_trainer.train import CHECKPOINT_NAME, train
from trainer_configs import tiny_config


def test_eval_prints_the_papers_table(capsys):
    args = ["--policy", "navigate", "--scenario", "basic", "--agents", "10,20", "--trials", "30"]
    assert eval_cli.main(args) == 0
    out = capsys.readouterr().out
    assert "| N | trials | success rate | collision rate |" in out
    rows = [line for line in out.splitlines() if line.startswith("| 10 ") or line.startswith("| 20 ")]
    assert len(rows) == 2 and all("| 30 |" in row for row in rows)


def test_eval_json_holds_every_figure(capsys):
    eval_cli.main(["--policy", "random", "--scenario", "circle_transport", "--trials", "20", "--json"])
    result = json.loads(capsys.readouterr().out)
    (row,) = result["results"]
    assert row["agents"] == 20 and row["trials"] == 20
    total = row["success_rate"] + row["collision_rate"] + row["timeout_rate"]
    assert total == pytest.approx(1.0)


def _refuse_constant(name: str) -> None:
    raise ValueError(f"not JSON: {name}")


def test_eval_json_is_strict_json_when_nothing_arrives(capsys):
    # one step: no trial ends, so every rate and the EDP have no value (NaN inside)
    assert eval_cli.main(["--agents", "4", "--trials", "4", "--max-steps", "1", "--json"]) == 0
    text = capsys.readouterr().out
    result = json.loads(text, parse_constant=_refuse_constant)  # NaN / Infinity would raise
    (row,) = result["results"]
    assert row["trials"] == 0 and row["edp_mean"] is None and row["success_rate"] is None


def test_eval_names_the_builtin_scenarios_for_an_unknown_one(capsys):
    assert eval_cli.main(["--scenario", "basik"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("swarmnav-eval: --scenario: unknown scenario 'basik'") and "Errno" not in err
    assert "basic" in err and "four_wall" in err


def test_eval_refuses_a_bad_agent_list():
    with pytest.raises(SystemExit):
        eval_cli.main(["--agents", "40,x"])


def test_eval_refuses_a_file_that_is_not_a_checkpoint(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    assert eval_cli.main(["--checkpoint", str(bad)]) == 2
    assert "is not a swarmnav checkpoint" in capsys.readouterr().err


def test_a_trained_checkpoint_writes_the_table_and_figures(server_address, tmp_path, capsys):
    config = tiny_config()
    config.model.frame_stack = 2  # the evaluation keeps the same per-agent stacks as training
    train(config, tmp_path / "run", [server_address], progress=False, max_updates=3)
    out = tmp_path / "eval"
    args = [
        "--checkpoint",
        str(tmp_path / "run" / CHECKPOINT_NAME),
        "--agents",
        "4,8",
        "--trials",
        "10",
        "--out",
        str(out),
        "--json",
    ]
    assert eval_cli.main(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert [r["agents"] for r in result["results"]] == [4, 8]
    assert all(r["trials"] == 10 for r in result["results"])
    for name in ("results.csv", "results.json", "trajectories.png", "crowdedness.png", "learning_curve.png"):
        assert (out / name).stat().st_size > 0, name


def test_tables_put_ours_beside_the_papers_rows(tmp_path, capsys):
    from swarmnav_trainer.cli import tables

    out = tmp_path / "tables.json"
    args = ["--navigate", "--scenario", "four_wall", "--trials", "10", "--json", str(out)]
    assert tables.main(args) == 0
    text = capsys.readouterr().out
    assert "| 30 | paper: 4 FC | 0.969 | 1.177 / – | 0.030 |" in text
    assert "| 30 | **ours: navigate** |" in text
    assert json.loads(out.read_text())["four_wall"]["navigate"]["30"]["trials"] == 10


def test_the_committed_checkpoint_beats_navigate(capsys):
    from pathlib import Path

    checkpoint = Path(__file__).resolve().parents[2] / "checkpoints" / "basic-hybrid-4fc.pt"
    args = ["--scenario", "basic", "--agents", "80", "--trials", "300", "--json"]
    assert eval_cli.main(["--checkpoint", str(checkpoint), *args]) == 0
    (trained,) = json.loads(capsys.readouterr().out)["results"]
    assert eval_cli.main(["--policy", "navigate", *args]) == 0
    (navigate,) = json.loads(capsys.readouterr().out)["results"]
    assert trained["trials"] == navigate["trials"] == 300
    assert trained["success_rate"] > navigate["success_rate"] + 0.3
    assert trained["collision_rate"] < navigate["collision_rate"] - 0.3


def test_a_temperature_samples_the_checkpoint_and_a_bad_one_is_refused(capsys):
    from pathlib import Path

    checkpoint = Path(__file__).resolve().parents[2] / "checkpoints" / "basic-hybrid-4fc.pt"
    args = ["--checkpoint", str(checkpoint), "--scenario", "circle_transport", "--trials", "20",
            "--max-steps", "3000", "--json"]  # fmt: skip
    assert eval_cli.main([*args, "--temperature", "0.3"]) == 0
    tempered = json.loads(capsys.readouterr().out)
    assert tempered["policy"] == "hybrid (basic-hybrid-4fc.pt, temperature 0.3)"
    assert tempered["results"][0]["trials"] == 20  # greedy agents deadlock here; sampled ones arrive
    assert tempered["results"][0]["success_rate"] > 0.5
    for bad in ("-1", "nan", "inf"):
        with pytest.raises(SystemExit) as caught:
            eval_cli.main([*args, "--temperature", bad])
        assert caught.value.code == 2
        assert "--temperature" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # one way of choosing actions at a time
        eval_cli.main([*args, "--temperature", "0.5", "--sample"])


def test_tables_name_the_temperature_of_the_checkpoint_rows_only(tmp_path, capsys):
    from pathlib import Path

    from swarmnav_trainer.cli import tables

    checkpoint = Path(__file__).resolve().parents[2] / "checkpoints" / "basic-hybrid-4fc.pt"
    out = tmp_path / "tables.json"
    args = ["--checkpoint", f"hybrid={checkpoint}", "--navigate", "--scenario", "circle_transport",
            "--trials", "5", "--max-steps", "2000", "--temperature", "0.3", "--mask-contact-moves",
            "--json", str(out)]  # fmt: skip
    assert tables.main(args) == 0
    text = capsys.readouterr().out
    assert "| 20 | **ours: hybrid, contact moves masked, temperature 0.3** |" in text
    assert "| 20 | **ours: navigate, contact moves masked** |" in text  # navigate never samples
    rows = json.loads(out.read_text())["circle_transport"]
    assert sorted(rows) == ["hybrid, contact moves masked, temperature 0.3", "navigate, contact moves masked"]


def test_masking_blocked_moves_removes_static_collisions(tmp_path, capsys):
    from swarmnav_trainer.cli import tables

    args = ["--policy", "random", "--scenario", "four_wall", "--trials", "100", "--json"]
    assert eval_cli.main(args) == 0
    (plain,) = json.loads(capsys.readouterr().out)["results"]
    assert eval_cli.main([*args, "--mask-blocked-moves"]) == 0
    masked = json.loads(capsys.readouterr().out)
    assert masked["policy"] == "random, blocked moves masked"
    (row,) = masked["results"]
    assert plain["static_collision_rate"] > 0.0  # random moves walk into the walls
    assert row["static_collision_rate"] == 0.0 and row["trials"] == 100
    out = tmp_path / "tables.json"
    args = ["--navigate", "--scenario", "four_wall", "--trials", "10", "--mask-blocked-moves",
            "--json", str(out)]  # fmt: skip
    assert tables.main(args) == 0
    assert "| 30 | **ours: navigate, blocked moves masked** |" in capsys.readouterr().out
    assert json.loads(out.read_text())["four_wall"]["navigate, blocked moves masked"]["30"]["trials"] == 10


def test_masking_contact_moves_removes_agent_collisions(tmp_path, capsys):
    from swarmnav_trainer.cli import tables

    args = ["--policy", "navigate", "--scenario", "cross_road", "--agents", "40", "--trials", "200", "--json"]
    assert eval_cli.main(args) == 0
    (plain,) = json.loads(capsys.readouterr().out)["results"]
    assert eval_cli.main([*args, "--mask-contact-moves", "--max-steps", "3000"]) == 0
    masked = json.loads(capsys.readouterr().out)
    assert masked["policy"] == "navigate, contact moves masked"
    (row,) = masked["results"]
    assert plain["collision_rate"] > 0.5  # a0 alone: no avoidance
    assert row["collision_rate"] == row["static_collision_rate"] == 0.0
    out = tmp_path / "tables.json"
    args = ["--navigate", "--scenario", "four_wall", "--trials", "10", "--mask-blocked-moves",
            "--mask-contact-moves", "--max-steps", "3000", "--json", str(out)]  # fmt: skip
    assert tables.main(args) == 0
    label = "navigate, blocked and contact moves masked"
    assert f"| 30 | **ours: {label}** |" in capsys.readouterr().out
    assert json.loads(out.read_text())["four_wall"][label]["30"]["trials"] >= 0


def test_tables_refuse_a_trial_count_below_one():
    from swarmnav_trainer.cli import tables

    with pytest.raises(SystemExit):
        tables.main(["--navigate", "--trials", "0"])
