"""`swarmnav-bench grpc` runs end to end (a smoke test: figures exist, no timing asserted)."""

from __future__ import annotations

import json

from swarmnav_server.cli import bench


def test_bench_grpc_json_holds_every_figure(capsys):
    bench.main(["grpc", "--agents", "40", "--wide-worlds", "2", "--seconds", "0.2", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert set(result["step_vs_echo"]) == {"unary", "stream"}
    assert all(rate > 0 for rate in result["echo_round_trips_per_s"].values())
    assert all(rate > 0 for rate in result["step_per_s"].values())
    sizes = result["payload_bytes"]
    # at 40 agents the per-element scales and offsets of uint8 (8 bytes each) are amortised
    assert sizes["response_uint8"] < sizes["response_float16"] < sizes["response_float32"]
    assert result["wide"]["worlds"] == 2 and result["wide"]["agent_steps_per_s"] > 0
