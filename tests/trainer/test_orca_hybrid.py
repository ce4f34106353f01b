"""configs/orca_hybrid.yaml: ``a0_mode: orca`` reaches the server and in-process evaluation,
and the trainer runs on it against the real local server."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from swarmnav import Client
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.kinematics import NAVIGATE
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World
from swarmnav_trainer.checkpoint import read_checkpoint
from swarmnav_trainer.config import load_config
from swarmnav_trainer.policies import checkpoint_policy
from swarmnav_trainer.reporting import PROGRESS_NAME, read_progress
from swarmnav_trainer.train import BEST_NAME, CHECKPOINT_NAME, train
from swarmnav_trainer.worlds import trained_world_config, world_overrides

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "orca_hybrid.yaml"


def test_the_config_trains_and_evaluates_in_a_world_with_orca_backed_a0():
    config = load_config(CONFIG)
    assert world_overrides(config) == {"turn_unit": "radians", "a0_mode": "orca"}
    assert trained_world_config(config) == WorldConfig(turn_unit="radians", a0_mode="orca")


def test_a_session_reset_with_a0_mode_orca_steps_as_the_in_process_world(server_address):
    """The override crosses the wire: a session's a0 walk is the in-process orca world's,
    not the path-following one's."""
    overrides = world_overrides(load_config(CONFIG))
    basic = builtin_scenarios()["basic"]
    configs = {mode: WorldConfig.from_dict({**overrides, "a0_mode": mode}) for mode in ("orca", "path")}
    worlds = {mode: World(basic, config, 12, seed=7) for mode, config in configs.items()}
    batches = {mode: [] for mode in worlds}
    for mode, world in worlds.items():  # first: the kernels compile here, not in a step's deadline
        world.reset()
        for _ in range(30):
            batches[mode].append(world.step(np.full(12, NAVIGATE)).observations)
    with Client(server_address) as client:
        client.reset("basic", agent_count=12, seed=7, config=overrides)
        for t in range(30):
            client.send(np.full(12, NAVIGATE, np.int32))
            decision, _ = client.recv()
            np.testing.assert_array_equal(decision.obs, batches["orca"][t])
    assert not np.array_equal(worlds["orca"].positions, worlds["path"].positions)


def test_two_updates_on_the_local_server_then_validation_and_evaluation_in_the_orca_world(tmp_path):
    overrides = {
        "env.agents": 4, "env.worlds": 1, "env.sessions": 1, "env.arena_size": 30.0,
        "model.hidden_units": 16, "model.layers": 1, "model.frame_stack": 1,
        "ppo.buffer_size": 64, "ppo.batch_size": 64, "ppo.epochs": 1,
        "validation.every": 1, "validation.scenarios": {"basic": 4}, "validation.trials": 4,
        "validation.max_steps": 50, "validation.worlds": 1,
    }  # fmt: skip
    config = load_config(CONFIG, overrides)
    result = train(config, tmp_path, progress=False, max_updates=2)
    assert result.updates == 2
    rows = read_progress(tmp_path / PROGRESS_NAME)
    assert [row["update"] for row in rows] == [1, 2]
    assert all(np.isfinite(row["validation/score"]) for row in rows)
    saved = read_checkpoint(tmp_path / CHECKPOINT_NAME)
    assert saved["config"]["env"]["world"]["a0_mode"] == "orca"
    policy = checkpoint_policy(tmp_path / BEST_NAME)
    assert policy.world_config.a0_mode == "orca"
