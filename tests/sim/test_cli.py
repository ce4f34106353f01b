"""The in-process command swarmnav-bench sim."""

from __future__ import annotations

import json

from swarmnav_server.cli import bench


def test_bench_sim_json_holds_the_throughput(capsys):
    bench.main(["sim", "--agents", "20", "--seconds", "0.2", "--no-scaling", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert result["throughput"]["agents"] == 20
    assert result["throughput"]["agent_steps_per_s"] > 0


def test_bench_keeps_to_the_simulator_and_the_server(capsys):
    # the trainer's benchmarks are swarmnav-train-bench: a [server] install has no torch
    choices = next(a for a in bench.parser()._actions if a.dest == "command").choices
    assert set(choices) == {"sim", "orca", "grpc", "load", "rllib"}  # rllib: both halves subprocesses
    bench.parser().print_help()
    assert "train" not in capsys.readouterr().out


def test_bench_sim_names_the_builtin_scenarios_for_an_unknown_one(capsys):
    assert bench.main(["sim", "--scenario", "basik", "--seconds", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("swarmnav-bench: unknown scenario 'basik'") and "four_wall" in err
