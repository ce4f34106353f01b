"""`swarmnav-bench load`: concurrent client processes against a real server process."""

from __future__ import annotations

import json
import math

import pytest
from swarmnav_server.cli import bench


def test_load_bench_prints_every_figure_as_json(capsys: pytest.CaptureFixture[str]) -> None:
    code = bench.main(["load", "--clients", "3", "--seconds", "1", "--baseline-seconds", "0.5",
                       "--agents", "10", "--server-processes", "2", "--json"])  # fmt: skip
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    load, baseline = result["load"], result["baseline"]
    assert load["clients"] == 3 and baseline["clients"] == 1
    assert result["server_processes"] == 2
    assert load["errors"] == baseline["errors"] == 0 and load["error_messages"] == []
    assert load["steps"] > 0 and baseline["steps"] > 0
    assert load["agent_steps_per_s"] == pytest.approx(load["steps"] * 10 / 1.0)
    assert 0 < load["latency_p50_ms"] <= load["latency_p99_ms"]
    assert result["p99_over_p50"] == pytest.approx(load["latency_p99_ms"] / load["latency_p50_ms"])
    expected = load["agent_steps_per_s"] / (baseline["agent_steps_per_s"] * result["cores"])
    assert math.isclose(result["vs_baseline_times_cores"], expected)


@pytest.mark.parametrize("flag", ["--clients", "--seconds", "--agents", "--server-processes"])
def test_load_bench_refuses_non_positive_settings(flag: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as caught:
        bench.main(["load", flag, "0"])
    assert caught.value.code == 2
    assert flag in capsys.readouterr().err
