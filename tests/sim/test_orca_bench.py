"""`swarmnav-bench orca` and `sim --policy orca`: ORCA's pace, in-process."""

from __future__ import annotations

import json

import pytest
from swarmnav_server.cli import bench


def test_bench_orca_reports_each_agent_count(capsys):
    assert bench.main(["orca", "--agents", "10,20", "--seconds", "0.1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [row["agents"] for row in rows] == [10, 20]
    for row in rows:  # the whole step costs more than ORCA's part of it
        assert 0 < row["agent_steps_per_s"] < row["orca_agent_steps_per_s"]
    assert bench.main(["orca", "--agents", "10", "--seconds", "0.1"]) == 0
    assert capsys.readouterr().out.startswith("orca: ")


def test_bench_sim_runs_the_orca_policy(capsys):
    bench.main(["sim", "--policy", "orca", "--agents", "20", "--seconds", "0.1", "--no-scaling", "--json"])
    assert json.loads(capsys.readouterr().out)["throughput"]["agent_steps_per_s"] > 0


def test_bench_orca_refuses_a_bad_agent_list():
    with pytest.raises(SystemExit):
        bench.main(["orca", "--agents", "80,x"])
