"""Typed configs: YAML files, command-line overrides, errors that name the key."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from swarmnav_trainer.cli import train as train_cli
from swarmnav_trainer.config import (
    ConfigError,
    TrainConfig,
    dump_yaml,
    field_docs,
    load_config,
    overrides_from_args,
    read_config_file,
)

ROOT = Path(__file__).resolve().parents[2]
SECTIONS = "env, model, ppo, run, validation"
LEARNING_RATE = "(did you mean learning_rate? known: gamma, gae_lambda, clip, learning_rate, anneal_lr, "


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
        ({"ppo": {"learnin_rate": 1}}, r"ppo.learnin_rate: unknown key \(did you mean learning_rate\? "),
        ({"ppo": {"zzz": 1}}, r"ppo.zzz: unknown key \(known: gamma, gae_lambda, clip, learning_rate, "),
        ({"trainer": {}}, r"unknown section 'trainer' \(known: env, model, ppo, run, validation\)"),
        ({"mode": {}}, r"unknown section 'mode' \(did you mean model\? known: env, "),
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


def test_a_misspelled_override_lists_the_sections_known_keys():
    with pytest.raises(ConfigError, match=r"run.sed: unknown key \(did you mean seed\? known: method, "):
        load_config(ROOT / "configs" / "basic.yaml", {"run.sed": 3})


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--ppo.learnin_rate", "1e-4"], f"--ppo.learnin_rate: unknown key {LEARNING_RATE}"),
        (["--ppo.learnin_rate=1e-4"], f"--ppo.learnin_rate: unknown key {LEARNING_RATE}"),
        (["--trainer.seed", "1"], f"--trainer.seed: unknown section 'trainer' (known: {SECTIONS})"),
        (["--confg", "x.yaml"], "unrecognized arguments: --confg x.yaml"),
    ],
)  # fmt: skip
def test_a_misspelled_flag_lists_the_known_names(argv, message, capsys):
    with pytest.raises(SystemExit) as exited:
        train_cli.parser().parse_args(argv)
    assert exited.value.code == 2
    assert f"swarmnav-train: error: {message}" in capsys.readouterr().err


def test_every_field_is_documented_and_its_flag_shows_the_doc_and_default():
    help_text = " ".join(train_cli.parser().format_help().split())
    items = list(field_docs())
    assert len(items) == sum(len(section) for section in TrainConfig().to_dict().values())
    for item in items:
        assert item.doc, f"{item.section}.{item.name}: no doc"
        flag = f"--{item.section}.{item.name} VALUE {' '.join(item.doc.split())}"
        assert flag in help_text
        assert re.search(rf"{re.escape(flag)}[^-]*\(default: {re.escape(item.default)}\)", help_text), flag


def write(path: Path, values: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(values), encoding="utf-8")
    return path


def test_a_base_is_merged_under_the_file_mappings_key_by_key_lists_and_scalars_replaced(tmp_path):
    world = {"turn_unit": "radians", "rewards": {"crowding": -0.01, "arrival": 1.0}, "obstacles": [1, 2]}
    write(tmp_path / "shared" / "parent.yaml", {"env": {"agents": 40, "world": world}, "ppo": {"epochs": 5}})
    child = write(tmp_path / "child.yaml", {
        "base": "shared/parent.yaml",
        "env": {"world": {"rewards": {"crowding": -0.05}, "obstacles": [3]}},
        "run": {"seed": 7},
    })  # fmt: skip
    config = load_config(child)
    assert config.env.agents == 40 and config.ppo.epochs == 5 and config.run.seed == 7
    merged = {"turn_unit": "radians", "rewards": {"crowding": -0.05, "arrival": 1.0}, "obstacles": [3]}
    assert config.env.world == merged
    assert "base" not in read_config_file(child)


def test_a_base_is_found_relative_to_its_file_and_may_have_a_base(tmp_path, monkeypatch):
    write(tmp_path / "a" / "grand.yaml", {"model": {"layers": 2, "hidden_units": 32}})
    write(tmp_path / "a" / "parent.yaml", {"base": "grand.yaml", "model": {"layers": 3}})
    child = write(tmp_path / "b" / "child.yaml", {"base": "../a/parent.yaml", "model": {"frame_stack": 1}})
    monkeypatch.chdir(tmp_path / "b")
    config = load_config(child)
    assert (config.model.hidden_units, config.model.layers, config.model.frame_stack) == (32, 3, 1)


def test_overrides_apply_after_the_base_and_replace_the_whole_value():
    args = train_cli.parser().parse_args(["--run.total_steps", "1000", "--env.world", "{max_trial_steps: 9}"])
    config = load_config(ROOT / "configs" / "basic_masked.yaml", overrides_from_args(args))
    assert config.run.total_steps == 1000 and config.ppo.epochs == 3
    assert config.env.world == {"max_trial_steps": 9}


def test_a_missing_base_is_refused_with_the_file_and_key(tmp_path):
    child = write(tmp_path / "a.yaml", {"base": "b.yaml"})
    with pytest.raises(ConfigError) as caught:
        load_config(child)
    assert str(caught.value) == f"{child}: base: {tmp_path / 'b.yaml'} does not exist"


def test_a_cycle_of_bases_is_refused_with_the_cycle(tmp_path):
    a = write(tmp_path / "a.yaml", {"base": "b.yaml"})
    write(tmp_path / "b.yaml", {"base": "./a.yaml"})
    with pytest.raises(ConfigError) as caught:
        load_config(a)
    b = tmp_path / "b.yaml"
    assert str(caught.value) == f"{b}: base: cycle {a} -> {b} -> {tmp_path / 'a.yaml'}"
    itself = write(tmp_path / "itself.yaml", {"base": "itself.yaml"})
    with pytest.raises(ConfigError, match=r"itself.yaml: base: cycle .*itself.yaml -> .*itself.yaml$"):
        load_config(itself)


@pytest.mark.parametrize(
    ("base_text", "message"),
    [
        ("[nested", "{child}: base: {base} is not valid YAML"),
        ("- a list", "{child}: base: {base} must hold a mapping of sections"),
        ("ppo: {epochz: 3}", "ppo.epochz: unknown key"),
        ("base: 3", "{base}: base: expected a file name (relative to the file), got 3"),
    ],
)
def test_a_bad_base_is_refused_with_the_file_that_named_it(base_text, message, tmp_path):
    base = tmp_path / "parent.yaml"
    base.write_text(base_text, encoding="utf-8")
    child = write(tmp_path / "child.yaml", {"base": "parent.yaml"})
    with pytest.raises(ConfigError) as caught:
        load_config(child)
    assert str(caught.value).startswith(message.format(child=child, base=base))


@pytest.mark.parametrize("base", [None, "", ["a.yaml"]])
def test_a_base_that_is_not_a_file_name_is_refused(base, tmp_path):
    child = write(tmp_path / "child.yaml", {"base": base})
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(child))}: base: expected a file name"):
        load_config(child)


@pytest.mark.parametrize("base", ["a\0b", "x" * 5000])
def test_a_base_name_the_system_cannot_open_is_refused(base, tmp_path):
    child = write(tmp_path / "child.yaml", {"base": base})
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(child))}: base: cannot read '"):
        load_config(child)


def test_bases_whose_mappings_hold_themselves_are_refused(tmp_path):
    (tmp_path / "parent.yaml").write_text("env: {world: &a {k: *a}}\n", encoding="utf-8")
    child = tmp_path / "child.yaml"
    child.write_text("base: parent.yaml\nenv: {world: &b {k: *b}}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(child))}: base: .* merge too deeply"):
        load_config(child)


def test_the_saved_config_is_resolved_and_repeats_the_run_without_its_base(tmp_path):
    config = load_config(ROOT / "configs" / "basic_masked.yaml")
    saved = tmp_path / "config.yaml"
    saved.write_text(dump_yaml(config), encoding="utf-8")
    values = yaml.safe_load(saved.read_text(encoding="utf-8"))
    assert "base" not in values and values == config.to_dict()
    assert load_config(saved) == config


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
