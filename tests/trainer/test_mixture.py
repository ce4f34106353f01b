"""Training on a mixture of scenarios: the config, the per-session draw, per-scenario figures."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import pytest
import torch
from swarmnav_trainer.checkpoint import read_checkpoint
from swarmnav_trainer.config import ConfigError, MixtureEntry, TrainConfig, load_config, mixture_entries
from swarmnav_trainer.mixture import Draw, check_scenarios, draw
from swarmnav_trainer.reporting import PROGRESS_NAME, read_progress
from swarmnav_trainer.train import CHECKPOINT_NAME, train
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from trainer_configs import tiny_config

ROOT = Path(__file__).resolve().parents[2]
TWO_MAPS = {"basic": {"weight": 1.0, "agents": [2, 4]}, "group_swap": {"weight": 1.0, "agents": [2, 4]}}


def mixed(mixture: dict | None = None, **env) -> TrainConfig:
    """`tiny_config` on a mixture: the scenarios' own arenas, trials of 20 steps."""
    values = tiny_config().to_dict()
    values["env"].update(
        scenario="basic", agents=80, arena_size=0.0, world={"max_trial_steps": 20},
        mixture=TWO_MAPS if mixture is None else mixture, reset_every=1, **env,
    )  # fmt: skip
    return TrainConfig.from_dict(values)


def test_a_mixture_file_resolves_to_its_entries(tmp_path):
    path = tmp_path / "mixed.yaml"
    path.write_text(
        "env:\n  mixture:\n    basic: {weight: 3, agents: [40, 80]}\n    pillars: {agents: 20}\n"
        "  reset_every: 4\n",
        encoding="utf-8",
    )
    config = load_config(path)
    assert config.env.reset_every == 4
    assert mixture_entries(config.env) == [
        MixtureEntry("basic", 3.0, (40, 80)),
        MixtureEntry("pillars", 1.0, (20, 20)),  # weight 1 when left out; N alone is [N, N]
    ]


def test_the_general_config_draws_from_known_scenarios_with_ranges_of_n():
    env = load_config(ROOT / "configs" / "general.yaml").env
    check_scenarios(env)
    assert len(mixture_entries(env)) > 1 and env.reset_every > 0
    assert any(entry.agents[0] < entry.agents[1] for entry in mixture_entries(env))


def test_without_a_mixture_nothing_changes():
    config = TrainConfig()
    assert config.env.mixture == {} and config.env.reset_every == 0 and mixture_entries(config.env) == []
    assert draw(config.env, 0, 7, 1) == Draw("basic", 80)
    check_scenarios(config.env)  # nothing to check


@pytest.mark.parametrize(
    ("env", "field", "says"),
    [
        ({"mixture": {"basic": {"weight": 0, "agents": 4}}}, "env.mixture.basic.weight", "must be > 0"),
        ({"mixture": {"basic": {"weight": "heavy", "agents": 4}}}, "env.mixture.basic.weight", "a number"),
        ({"mixture": {"basic": {"weight": 1}}}, "env.mixture.basic.agents", "missing"),
        ({"mixture": {"basic": {"agents": [5, 2]}}}, "env.mixture.basic.agents", "LO <= HI"),
        ({"mixture": {"basic": {"agents": [0, 2]}}}, "env.mixture.basic.agents", "1..10000"),
        ({"mixture": {"basic": {"agents": [1, 2, 3]}}}, "env.mixture.basic.agents", "[LO, HI]"),
        ({"mixture": {"basic": {"agents": True}}}, "env.mixture.basic.agents", "an integer N"),
        ({"mixture": {"basic": {"agents": 4, "arena": 9}}}, "env.mixture.basic.arena", "unknown key"),
        ({"mixture": {"basic": 4}}, "env.mixture.basic", "expected a mapping"),
        ({"mixture": {7: {"agents": 4}}}, "env.mixture", "scenario names"),
        ({"mixture": ["basic"]}, "env.mixture", "expected a mapping"),
        ({"mixture": TWO_MAPS, "scenario": "pillars"}, "env.scenario", "leave env.scenario"),
        ({"mixture": TWO_MAPS, "agents": 40}, "env.agents", "leave env.agents"),
        ({"reset_every": -1}, "env.reset_every", "must be >= 0"),
    ],
)
def test_bad_mixture_settings_are_refused_naming_the_field(env, field, says):
    with pytest.raises(ConfigError) as error:
        TrainConfig.from_dict({"env": env})
    message = str(error.value)
    assert message.startswith(f"{field}:") and says in message, message


def test_an_unknown_scenario_is_refused_with_the_known_ones_and_changes_nothing(tmp_path):
    config = mixed({"basic": {"agents": 4}, "bsaic_typo": {"agents": 4}})
    known = r"env\.mixture\.bsaic_typo: unknown scenario \(known: .*basic.*pillars"
    with pytest.raises(ConfigError, match=known):
        check_scenarios(config.env)
    run_dir = tmp_path / "run"
    with pytest.raises(ConfigError, match="bsaic_typo"):
        train(config, run_dir, progress=False)
    assert not run_dir.exists()


def test_the_draw_is_a_function_of_seed_update_and_session_and_follows_the_weights():
    env = mixed({"basic": {"weight": 1.0, "agents": [3, 6]}, "pillars": {"weight": 3.0, "agents": 9}}).env
    draws = [draw(env, 5, update, session) for update in range(1000) for session in range(4)]
    assert draws == [draw(env, 5, update, session) for update in range(1000) for session in range(4)]
    assert draws != [draw(env, 6, update, session) for update in range(1000) for session in range(4)]
    counts = Counter(d.scenario for d in draws)
    assert abs(counts["pillars"] / len(draws) - 0.75) < 0.03, counts  # 4000 draws: sd ≈ 0.007
    assert {d.agents for d in draws if d.scenario == "pillars"} == {9}
    basic = Counter(d.agents for d in draws if d.scenario == "basic")
    assert sorted(basic) == [3, 4, 5, 6] and min(basic.values()) > len(draws) / 4 / 4 * 0.7, basic


def _seed_drawing_both_maps_and_two_sizes(config: TrainConfig) -> int:
    """A run seed whose draws at updates 0 and 1 (the two updates' sessions) use both
    scenarios and give the sessions two different agent totals."""
    env, sessions = config.env, config.env.sessions
    for seed in range(1000):
        draws = [[draw(env, seed, update, s) for s in range(sessions)] for update in (0, 1)]
        names = {d.scenario for update in draws for d in update}
        totals = {sum(d.agents for d in update) for update in draws}
        if len(names) == 2 and len(totals) == 2:
            return seed
    raise AssertionError("no seed below 1000 draws both maps")  # pragma: no cover


def test_two_updates_on_a_mixture_log_each_scenarios_outcomes(server_address, tmp_path):
    config = mixed()
    config.run.seed = _seed_drawing_both_maps_and_two_sizes(config)
    config.validation = TrainConfig.from_dict(
        {"validation": {"every": 2, "scenarios": {"basic": 3, "group_swap": 4}, "trials": 6, "max_steps": 40}}
    ).validation
    result = train(config, tmp_path, [server_address], progress=False, max_updates=2)
    rows = read_progress(tmp_path / PROGRESS_NAME)
    assert result.updates == 2 and len(rows) == 2
    # each update collects ceil(buffer_size / slots) steps of every agent of its sessions' draws
    for update, row in enumerate(rows):
        slots = sum(draw(config.env, config.run.seed, update, s).agents for s in range(2)) * config.env.worlds
        steps = math.ceil(config.ppo.buffer_size / slots) * slots
        assert row["agent_steps"] - (rows[update - 1]["agent_steps"] if update else 0) == steps
    events = EventAccumulator(str(tmp_path / "tb"))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    last = {tag: events.Scalars(tag)[-1].value for tag in tags}
    for name in TWO_MAPS:
        for figure in ("trials", "success", "collision", "timeout", "sessions"):
            assert f"scenario/{name}/{figure}" in tags, (name, figure)
        assert last[f"scenario/{name}/trials"] > 0
        rates = sum(last[f"scenario/{name}/{k}"] for k in ("success", "collision", "timeout"))
        assert rates == pytest.approx(1.0)
    # the scenarios' trials are the run's (both over the last 50 updates); two sessions a draw
    assert sum(last[f"scenario/{name}/trials"] for name in TWO_MAPS) == last["charts/trials"]
    assert sum(last[f"scenario/{name}/sessions"] for name in TWO_MAPS) == 2
    assert "validation/group_swap/success_rate" in tags and "validation/score" in tags


def test_resume_draws_as_the_run_it_continues(server_address, tmp_path):
    straight, stopped = tmp_path / "straight", tmp_path / "stopped"
    config = mixed()
    config.run.checkpoint_every = 2
    train(config, straight, [server_address], progress=False, max_updates=4)
    train(config, stopped, [server_address], progress=False, max_updates=2)
    train(config, stopped, [server_address], resume=True, progress=False, max_updates=2)
    a, b = read_checkpoint(straight / CHECKPOINT_NAME), read_checkpoint(stopped / CHECKPOINT_NAME)
    assert a["update"] == b["update"] == 4 and a["agent_steps"] == b["agent_steps"]
    for name, tensor in a["model"].items():
        assert torch.equal(tensor, b["model"][name]), name
    # the same draws, so the same experience (the windowed figures restart with the process)
    rewards = [[row["charts/step_reward"] for row in run["progress"]] for run in (a, b)]
    assert rewards[0] == rewards[1]


def test_the_learning_curve_of_a_mixture_run_draws_each_scenario(tmp_path):
    from swarmnav_trainer.plots import mixture_scenarios, plot_learning_curve

    rows = [
        {"agent_steps": 100 * i, "charts/success_rate": 0.5, "charts/collision_rate": 0.5,
         "charts/trial_return": 0.1, "scenario/basic/success": 0.6, "scenario/basic/collision": 0.4,
         "scenario/basic/timeout": 0.0, "scenario/procedural/success": float("nan"),
         "scenario/procedural/collision": float("nan"), "scenario/procedural/timeout": float("nan")}
        for i in range(1, 4)
    ]  # fmt: skip
    assert mixture_scenarios(rows) == ["basic", "procedural"]
    assert mixture_scenarios([{k: v for k, v in rows[0].items() if not k.startswith("scenario/")}]) == []
    plot_learning_curve(tmp_path / "curve.png", rows, "a mixture run")
    assert (tmp_path / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
