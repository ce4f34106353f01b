"""The in-process commands: swarmnav-eval and swarmnav-bench sim."""

from __future__ import annotations

import json

import pytest
from swarmnav_server.cli import bench
from swarmnav_server.cli import eval as eval_cli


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


def test_eval_refuses_a_bad_agent_list():
    with pytest.raises(SystemExit):
        eval_cli.main(["--agents", "40,x"])


def test_bench_sim_json_holds_the_throughput(capsys):
    bench.main(["sim", "--agents", "20", "--seconds", "0.2", "--no-scaling", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert result["throughput"]["agents"] == 20
    assert result["throughput"]["agent_steps_per_s"] > 0
