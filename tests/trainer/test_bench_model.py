"""`swarmnav-train-bench model`: the learner's pieces timed on random data of a config's shapes."""

from __future__ import annotations

import json

import pytest
from swarmnav_trainer.bench import _update_gflop
from swarmnav_trainer.cli import bench
from swarmnav_trainer.config import ModelConfig
from swarmnav_trainer.model import ActorCritic
from trainer_configs import tiny_config


def test_update_gflop_of_the_default_network_counts_its_matrix_products():
    # 288 inputs (3 frames of 96), 4 x 256 hidden, 6 logits and one value.
    model = ActorCritic(288, 6, ModelConfig(hidden_units=256, layers=4))
    actor = 288 * 256 + 3 * 256 * 256 + 256 * 6
    critic = 288 * 256 + 3 * 256 * 256 + 256 * 1
    per_row = 2 * (actor + critic) + 4 * (actor + critic) - 2 * (2 * 288 * 256)
    assert _update_gflop(model, 16384, 4) == pytest.approx(16384 * 4 * per_row / 1e9)
    assert 190 < _update_gflop(model, 16384, 4) < 200  # docs/benchmarks.md: "about 195 GFLOP"


def test_bench_model_prints_one_json_object(tmp_path, capsys):
    config = tiny_config()
    config.model.frame_stack = 3
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(config.to_dict()), encoding="utf-8")
    assert bench.main(["model", "--config", str(path), "--repeats", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["observation_size"] == 3 * 96  # the default observation: 45 + 45 + 2 + 1 + 2 + 1
    assert result["buffer_size"] == 512 and result["epochs"] == 4 and result["act_rows"] == 8
    assert 0 < result["update_seconds_fastest"] <= result["update_seconds"]
    assert result["act_ms"] > 0 and result["act_ms_one_thread"] > 0
    assert result["update_agent_steps_per_s"] == pytest.approx(512 / result["update_seconds"])
    assert result["update_gflop_per_s"] == pytest.approx(result["update_gflop"] / result["update_seconds"])
    assert result["matmul_gflop_per_s"] > 0


def test_bench_model_prints_its_figures_in_words(tmp_path, capsys):
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(tiny_config().to_dict()), encoding="utf-8")
    assert bench.main(["model", "--config", str(path), "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("model: one PPO update of 512 rows (4 epochs, minibatches of 128, 2x32 MLPs")
    assert "GFLOP/s" in out and "act on 8 rows" in out


THREAD_FLAGS = [([], None, "cores idle"), (["--threads", "auto"], None, "cores idle"),
                (["--threads", "1"], 1, "set by --threads")]  # fmt: skip


@pytest.mark.parametrize(("flag", "threads", "reason"), THREAD_FLAGS)
def test_bench_model_picks_its_threads_as_the_trainer_does(tmp_path, capsys, flag, threads, reason):
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(tiny_config().to_dict()), encoding="utf-8")
    assert bench.main(["model", "--config", str(path), "--repeats", "1", "--json", *flag]) == 0
    result = json.loads(capsys.readouterr().out)
    assert reason in result["threads_picked_by"] and result["threads"] >= 1
    if threads is not None:
        assert result["threads"] == threads


def test_bench_refuses_a_thread_count_that_is_neither_auto_nor_positive(capsys):
    for bad in ("0", "two"):
        with pytest.raises(SystemExit):
            bench.main(["model", "--threads", bad])
        assert f"--threads: auto or an integer >= 1, got {bad}" in capsys.readouterr().err
