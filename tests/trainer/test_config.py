"""Typed configs: YAML files, command-line overrides, errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest
from swarmnav_trainer.cli import train as train_cli
from swarmnav_trainer.config import ConfigError, TrainConfig, load_config, overrides_from_args

ROOT = Path(__file__).resolve().parents[2]


def test_the_paper_config_file_is_table_1():
    config = load_config(ROOT / "configs" / "paper_table1.yaml")
    assert config == TrainConfig()  # the dataclass defaults are Table 1
    assert (config.ppo.gamma, config.ppo.gae_lambda, config.ppo.clip) == (0.99, 0.95, 0.1)
    assert (config.model.hidden_units, config.model.layers) == (256, 4)
    assert (config.ppo.learning_rate, config.ppo.batch_size, config.ppo.buffer_size) == (3e-4, 2048, 2048)


def test_the_default_run_departs_from_table_1_in_rollouts_schedule_entropy_turn_unit_and_validation_only():
    basic, table1 = load_config(ROOT / "configs" / "basic.yaml").to_dict(), TrainConfig().to_dict()
    changed = {(section, key) for section in table1 for key in table1[section]
               if basic[section][key] != table1[section][key]}  # fmt: skip
    rollout = {("ppo", "buffer_size"), ("ppo", "batch_size"), ("ppo", "epochs")}
    schedule = {("ppo", "learning_rate"), ("run", "total_steps")}
    validation = {("validation", k) for k in ("every", "scenarios")}
    assert changed == rollout | schedule | {("ppo", "entropy_coef"), ("env", "world")} | validation
    ppo = basic["ppo"]
    assert (ppo["buffer_size"], ppo["batch_size"], ppo["epochs"]) == (16384, 4096, 4)
    assert ppo["entropy_coef"] == 0.002
    assert (ppo["learning_rate"], basic["run"]["total_steps"]) == (2e-4, 14_000_000)
    assert basic["env"]["world"] == {"turn_unit": "radians"}
    assert basic["validation"]["every"] == basic["run"]["checkpoint_every"]


def test_the_default_run_validates_on_no_test_scenario_but_its_training_one():
    basic = load_config(ROOT / "configs" / "basic.yaml")
    from swarmnav_trainer.paper import PAPER

    tested = {scenario for scenario, _ in PAPER}
    assert set(basic.validation.scenarios) & tested == {basic.env.scenario}
    assert basic.validation.scenarios[basic.env.scenario] == basic.env.agents


@pytest.mark.parametrize(("checkpoint", "config"), [
    ("basic-hybrid-4fc.pt", "basic.yaml"), ("basic-pure-rl-4fc.pt", "pure_rl.yaml"),
    ("basic-hybrid-masked-4fc.pt", "basic_masked.yaml"),
])  # fmt: skip
def test_each_committed_checkpoint_was_trained_with_its_config(checkpoint, config):
    from swarmnav_trainer.checkpoint import read_checkpoint

    payload = read_checkpoint(ROOT / "checkpoints" / checkpoint)
    trained = TrainConfig.from_dict(payload["config"]).to_dict()
    assert trained == load_config(ROOT / "configs" / config).to_dict()


def test_pure_rl_is_the_default_run_with_a0_masked():
    basic, pure = (load_config(ROOT / "configs" / name).to_dict() for name in ("basic.yaml", "pure_rl.yaml"))
    changed = {(section, key) for section in basic for key in basic[section]
               if basic[section][key] != pure[section][key]}  # fmt: skip
    assert changed == {("run", "method"), ("run", "total_steps")}
    assert (pure["run"]["method"], pure["run"]["total_steps"]) == ("pure_rl", 8_000_000)


def test_the_masked_run_is_the_default_run_with_both_masks_and_crowding_cut_to_30_minutes():
    names = ("basic.yaml", "basic_masked.yaml")
    basic, masked = (load_config(ROOT / "configs" / name).to_dict() for name in names)
    changed = {(section, key) for section in basic for key in basic[section]
               if basic[section][key] != masked[section][key]}  # fmt: skip
    assert changed == {("env", "world"), ("ppo", "epochs"), ("run", "total_steps")}
    masks = {"mask_blocked_moves": True, "mask_contact_moves": True, "rewards": {"crowding": -0.05}}
    assert masked["env"]["world"] == {**basic["env"]["world"], **masks}
    assert (masked["ppo"]["epochs"], masked["run"]["total_steps"]) == (3, 10_500_000)


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_config_loads(path):
    assert isinstance(load_config(path), TrainConfig)


def test_command_line_overrides_apply_on_top_of_the_file():
    args = train_cli.parser().parse_args(
        ["--ppo.learning_rate", "1e-4", "--run.method", "pure_rl", "--env.world", "{max_trial_steps: 500}"]
    )
    config = load_config(ROOT / "configs" / "basic.yaml", overrides_from_args(args))
    assert config.ppo.learning_rate == 1e-4 and config.run.method == "pure_rl"
    assert config.env.world == {"max_trial_steps": 500}


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"ppo": {"learnin_rate": 1}}, "ppo.learnin_rate: unknown key"),
        ({"trainer": {}}, "unknown section 'trainer'"),
        ({"ppo": {"gamma": "high"}}, "ppo.gamma: expected a number"),
        ({"model": {"layers": 0}}, "model.layers: must be >= 1"),
        ({"run": {"method": "pure"}}, "run.method: must be one of"),
        ({"ppo": {"batch_size": 4096}}, "ppo.batch_size: must be <= ppo.buffer_size"),
        ({"env": {"agents": 2.5}}, "env.agents: expected an integer"),
        ({"validation": {"every": -1}}, "validation.every: must be >= 0"),
        ({"validation": {"every": 5, "scenarios": {}}}, "validation.scenarios: at least one scenario"),
        ({"validation": {"scenarios": {"basic": 0}}}, "validation.scenarios.basic: N must be an integer"),
        ({"validation": {"scenarios": {"basic": True}}}, "validation.scenarios.basic: N must be an integer"),
        ({"validation": {"scenarios": ["basic"]}}, "validation.scenarios: expected a mapping"),
        ({"validation": {"trials": 0}}, "validation.trials: must be >= 1"),
        ({"validation": {"temperature": -0.5}}, "validation.temperature: must be >= 0"),
        ({"validation": {"temperature": "warm"}}, "validation.temperature: expected a number"),
    ],
)
def test_bad_values_name_the_key(values, message):
    with pytest.raises(ConfigError, match=message):
        TrainConfig.from_dict(values)


def test_a_missing_config_file_is_reported(tmp_path, capsys):
    assert train_cli.main(["--config", str(tmp_path / "nope.yaml"), "--run-dir", str(tmp_path)]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_a_run_dir_that_holds_a_run_is_not_overwritten(tmp_path, capsys):
    (tmp_path / "checkpoint.pt").write_bytes(b"earlier run")
    assert train_cli.main(["--run-dir", str(tmp_path)]) == 2
    assert "--resume continues it, --force starts over" in capsys.readouterr().err
    assert (tmp_path / "checkpoint.pt").read_bytes() == b"earlier run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.pt"]


def test_a_world_override_the_server_refuses_is_reported(server_address, tmp_path, capsys):
    args = [
        "--env",
        server_address,
        "--run-dir",
        str(tmp_path),
        "--no-progress",
        "--env.world",
        "{ray_count: 0}",
    ]
    assert train_cli.main(args) == 1
    assert "ray_count" in capsys.readouterr().err
