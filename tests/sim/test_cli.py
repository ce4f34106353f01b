"""The in-process command swarmnav-bench sim."""

from __future__ import annotations

import json

from swarmnav_server.cli import bench


def test_bench_sim_json_holds_the_throughput(capsys):
    bench.main(["sim", "--agents", "20", "--seconds", "0.2", "--no-scaling", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert result["throughput"]["agents"] == 20
    assert result["throughput"]["agent_steps_per_s"] > 0
