"""End-to-end training over real gRPC: reward rises, resume is exact, the bench runs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from swarmnav_trainer import train as train_module
from swarmnav_trainer.checkpoint import read_checkpoint
from swarmnav_trainer.cli import bench
from swarmnav_trainer.reporting import PROGRESS_NAME, read_progress
from swarmnav_trainer.train import BEST_MIN_TRIALS, BEST_NAME, CHECKPOINT_NAME, CONFIG_NAME, train
from trainer_configs import tiny_config

#: Updates in the training figures' window for the test (the trainer's `RECENT_UPDATES` is
#: 50): a window that fills, and a best.pt from it, within a run of `RISING_RUN_UPDATES`.
TEST_WINDOW_UPDATES = 15
RISING_RUN_UPDATES = 25


def test_reward_rises_when_collecting_from_two_servers(make_server, tmp_path, monkeypatch):
    monkeypatch.setattr(train_module, "RECENT_UPDATES", TEST_WINDOW_UPDATES)
    addresses = [make_server().address, make_server().address]
    config = tiny_config(total_steps=RISING_RUN_UPDATES * 528)
    config.env.sessions = 1
    result = train(config, tmp_path, addresses, progress=False)
    rows = read_progress(tmp_path / PROGRESS_NAME)
    assert result.updates == len(rows) and result.agent_steps >= config.run.total_steps
    first = np.mean([r["charts/step_reward"] for r in rows[:3]])
    last = np.mean([r["charts/step_reward"] for r in rows[-3:]])
    assert last > first + 0.002, (first, last)
    success = [r["charts/success_rate"] for r in rows]
    assert np.nanmean(success[-3:]) > np.nanmean(success[:3])
    assert (tmp_path / CONFIG_NAME).exists() and (tmp_path / CHECKPOINT_NAME).exists()
    assert list((tmp_path / "tb").iterdir()), "TensorBoard event file"
    # best.pt holds the update whose windowed success rate was highest (once the window was full)
    best = read_checkpoint(tmp_path / BEST_NAME)
    windowed = [
        r["charts/success_rate"]
        for r in rows[TEST_WINDOW_UPDATES - 1 :]
        if r["charts/trials"] >= BEST_MIN_TRIALS
    ]
    assert windowed, "no update had a full window with enough trials"
    assert best["best_success_rate"] == max(windowed)
    assert rows[best["update"] - 1]["charts/success_rate"] == max(windowed)


def test_resume_continues_exactly(server_address, tmp_path):
    straight, stopped = tmp_path / "straight", tmp_path / "stopped"
    config = tiny_config(checkpoint_every=2)
    train(config, straight, [server_address], progress=False, max_updates=4)
    train(config, stopped, [server_address], progress=False, max_updates=2)
    halfway = read_checkpoint(stopped / CHECKPOINT_NAME)
    assert halfway["update"] == 2
    train(config, stopped, [server_address], resume=True, progress=False, max_updates=2)
    a, b = read_checkpoint(straight / CHECKPOINT_NAME), read_checkpoint(stopped / CHECKPOINT_NAME)
    assert a["update"] == b["update"] == 4 and a["agent_steps"] == b["agent_steps"]
    for name, tensor in a["model"].items():
        assert torch.equal(tensor, b["model"][name]), name
    assert torch.equal(a["generator"], b["generator"])
    assert [r["charts/step_reward"] for r in a["progress"]] == [
        r["charts/step_reward"] for r in b["progress"]
    ]


def test_resume_without_a_checkpoint_names_the_file(server_address, tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        train(tiny_config(), tmp_path, [server_address], resume=True, progress=False)


def test_pure_rl_never_chooses_a0(server_address, tmp_path):
    config = tiny_config(method="pure_rl")
    train(config, tmp_path, [server_address], progress=False, max_updates=1)
    # the session had a0 masked: the trainer only sampled allowed actions, so training ran
    assert read_checkpoint(tmp_path / CHECKPOINT_NAME)["config"]["run"]["method"] == "pure_rl"


def test_bench_train_prints_one_json_object(tmp_path, capsys):
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(tiny_config().to_dict()), encoding="utf-8")
    assert bench.main(["train", "--config", str(path), "--updates", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["updates"] == 2 and result["agent_steps_per_s"] > 0
    assert result["collect_agent_steps_per_s"] > result["agent_steps_per_s"]


def test_collected_stacks_shift_within_a_trial_and_restart_after_it(server_address):
    from swarmnav import Client
    from swarmnav_trainer.rollout import Collector, Rollout
    from swarmnav_trainer.train import make_state, reset_sessions

    config = tiny_config()
    config.model.frame_stack = 3
    with Client(server_address, streaming=True) as client:
        reset_sessions([client], config, 0)
        size = client.behavior_spec.observation_size
        state = make_state(config, 3 * size, 6)
        collector = Collector([client], state.model, 0.99, state.generator, frame_stack=3)
        rollout = Rollout.empty(60, collector.slot_count, collector.input_size, 6)
        stats = collector.collect(rollout)
    assert rollout.dones.any() and stats.agent_steps == 60 * collector.slot_count
    for t in range(59):
        for slot in range(collector.slot_count):
            now, after = rollout.obs[t, slot].reshape(3, size), rollout.obs[t + 1, slot].reshape(3, size)
            if rollout.dones[t, slot]:  # a new trial: every frame is its first observation
                assert (after == after[-1]).all()
            else:
                assert np.array_equal(after[:2], now[1:])


def test_an_exported_policy_evaluates_but_does_not_resume(server_address, tmp_path):
    from swarmnav_trainer.checkpoint import export_policy
    from swarmnav_trainer.cli import eval as eval_cli

    train(tiny_config(), tmp_path, [server_address], progress=False, max_updates=1)
    export_policy(tmp_path / CHECKPOINT_NAME, tmp_path / "policy.pt")
    exported, full = read_checkpoint(tmp_path / "policy.pt"), read_checkpoint(tmp_path / CHECKPOINT_NAME)
    assert "optimizer" not in exported and exported["model"].keys() == full["model"].keys()
    assert eval_cli.main(["--checkpoint", str(tmp_path / "policy.pt"), "--agents", "4", "--trials", "5"]) == 0
    (tmp_path / "policy.pt").replace(tmp_path / CHECKPOINT_NAME)
    with pytest.raises(ValueError, match="policy export"):
        train(tiny_config(), tmp_path, [server_address], resume=True, progress=False)
