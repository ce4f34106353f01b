"""Validation during training: in-process scores (greedy or at a temperature), best.pt picked by them."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.evaluation import evaluate
from swarmnav_server.sim.metrics import Outcome, summarize
from swarmnav_server.sim.observation import observation_size
from swarmnav_server.sim.scenario import resolve_scenario
from swarmnav_trainer.checkpoint import load_model, read_checkpoint
from swarmnav_trainer.cli import train as train_cli
from swarmnav_trainer.config import ConfigError, TrainConfig
from swarmnav_trainer.model import ActorCritic
from swarmnav_trainer.policies import CheckpointPolicy
from swarmnav_trainer.reporting import PROGRESS_NAME, read_progress
from swarmnav_trainer.train import BEST_NAME, CHECKPOINT_NAME, make_validator, train
from swarmnav_trainer.validation import EDP, SCORE, Validator, is_better
from trainer_configs import tiny_config


def validated(every: int = 3, **validation) -> TrainConfig:
    values = tiny_config().to_dict()
    values["validation"] = {
        "every": every, "scenarios": {"basic": 4, "group_swap": 6}, "trials": 12, "max_steps": 300,
        **validation,
    }  # fmt: skip
    return TrainConfig.from_dict(values)


def untrained_model(config: TrainConfig) -> ActorCritic:
    torch.manual_seed(0)
    size = observation_size(WorldConfig()) * config.model.frame_stack
    return ActorCritic(size, 6, config.model)


@pytest.mark.parametrize(("scenario", "a0_prior", "arrivals"), [
    ("group_swap", 0.0, False),  # untrained, 60 steps: some trials end, in collisions
    ("basic", 20.0, True),  # a0 first: agents arrive
])  # fmt: skip
def test_scores_are_the_greedy_protocol_with_unfinished_trials_counted_as_failures(
    scenario, a0_prior, arrivals
):
    config = validated(scenarios={scenario: 6}, trials=40, max_steps=60)
    config.model.a0_prior = a0_prior
    model = untrained_model(config)
    figures = Validator(config, WorldConfig())(model)
    v = config.validation
    policy = CheckpointPolicy(model, config.model.frame_stack, 0.0, v.seed)
    result = evaluate(
        policy, resolve_scenario(scenario), 6, v.trials, WorldConfig(), v.worlds, v.seed, v.max_steps,
        policy.trials_ended,
    )  # fmt: skip
    outcomes = result.trials["outcome"]
    prefix = f"validation/{scenario}"
    assert 0 < len(outcomes) < v.trials  # 60 steps end few trials: the rest count as failures
    assert figures[f"{prefix}/success_rate"] == np.sum(outcomes == Outcome.ARRIVED) / v.trials
    assert figures[f"{prefix}/unfinished_rate"] == (v.trials - len(outcomes)) / v.trials
    assert figures[SCORE] == figures[f"{prefix}/success_rate"]
    arrived = result.trials[outcomes == Outcome.ARRIVED]
    assert (len(arrived) > 0) == arrivals
    edp = (arrived["travelled_distance"] - arrived["shortest_length"]) / arrived["shortest_length"]
    expected = edp.mean() if arrivals else math.nan  # no arrival: no EDP
    assert figures[f"{prefix}/edp_mean"] == pytest.approx(expected, nan_ok=True)
    assert figures[EDP] == pytest.approx(expected, nan_ok=True)
    assert set(figures) == set(Validator(config, WorldConfig()).figure_names())


def test_a_validation_temperature_samples_as_swarmnav_eval_does():
    config = validated(scenarios={"basic": 6}, trials=40, max_steps=120, temperature=0.5)
    config.model.a0_prior = 1.0  # a0 the most probable action, the others often drawn
    model = untrained_model(config)
    figures = Validator(config, WorldConfig())(model)
    v = config.validation
    policy = CheckpointPolicy(model, config.model.frame_stack, 0.5, v.seed)
    result = evaluate(
        policy, resolve_scenario("basic"), 6, v.trials, WorldConfig(), v.worlds, v.seed, v.max_steps,
        policy.trials_ended,
    )  # fmt: skip
    outcomes = result.trials["outcome"]
    arrived = np.sum(outcomes == Outcome.ARRIVED)
    assert arrived > 0  # so the EDPs below are numbers
    assert figures["validation/basic/success_rate"] == arrived / v.trials
    assert figures["validation/basic/unfinished_rate"] == (v.trials - len(outcomes)) / v.trials
    assert figures["validation/basic/edp_mean"] == pytest.approx(summarize(result.trials).edp_mean)
    config.validation.temperature = 0.0
    greedy = Validator(config, WorldConfig())(model)
    assert greedy["validation/basic/edp_mean"] != figures["validation/basic/edp_mean"]


def test_a_higher_score_wins_and_ties_go_to_the_lower_edp():
    assert is_better(0.9, 2.0, best_score=0.8, best_edp=0.1)
    assert not is_better(0.8, 0.01, best_score=0.9, best_edp=2.0)
    assert is_better(1.0, 0.05, best_score=1.0, best_edp=0.06)  # saturated: less detour wins
    assert not is_better(1.0, 0.06, best_score=1.0, best_edp=0.06)  # an exact tie keeps the first
    assert is_better(1.0, 0.5, best_score=1.0, best_edp=math.nan)  # a NaN EDP (no arrival) ties last
    assert not is_better(0.0, math.nan, best_score=0.0, best_edp=math.nan)
    assert not is_better(math.nan, 0.0, best_score=-1.0, best_edp=math.nan)  # not validated this update
    assert is_better(0.0, math.nan, best_score=-1.0, best_edp=math.nan)  # the first validation


def test_best_pt_is_the_checkpoint_with_the_highest_validation_score(server_address, tmp_path):
    result = train(validated(every=3), tmp_path, [server_address], progress=False, max_updates=7)
    rows = read_progress(tmp_path / PROGRESS_NAME)
    assert result.updates == len(rows) == 7
    validated_rows = [r["update"] for r in rows if not math.isnan(r[SCORE])]
    assert validated_rows == [3, 6, 7]  # every 3 updates, and the last
    swap = [r["validation/group_swap/success_rate"] for r in rows if r["update"] in (3, 6, 7)]
    assert not any(math.isnan(x) for x in swap)
    best = read_checkpoint(tmp_path / BEST_NAME)
    validations = [(int(r["update"]), r[SCORE], r[EDP]) for r in rows if not math.isnan(r[SCORE])]
    best_update, best_score, best_edp = validations[0]
    for update, score, edp in validations[1:]:
        if is_better(score, edp, best_score, best_edp):
            best_update, best_score, best_edp = update, score, edp
    assert best["update"] == best_update and best["best_validation_score"] == best_score
    assert best["best_validation_edp"] == pytest.approx(best_edp, nan_ok=True)
    # the saved model scores what the run logged for it
    model, config = load_model(best)
    figures = make_validator(config)(model)
    assert figures[SCORE] == pytest.approx(best_score)
    assert figures[EDP] == pytest.approx(best_edp, nan_ok=True)


def test_a_stop_request_skips_the_validation_so_the_checkpoint_is_written_at_once(server_address, tmp_path):
    rows_seen: list[int] = []

    def stop_after_update_4() -> bool:  # asked once after each update
        rows_seen.append(len(rows_seen) + 1)
        return len(rows_seen) >= 4

    config = validated(every=2)
    result = train(config, tmp_path, [server_address], progress=False, should_stop=stop_after_update_4)
    rows = read_progress(tmp_path / PROGRESS_NAME)
    assert result.updates == len(rows) == 4  # update 4 is due for validation, and the last
    assert [r["update"] for r in rows if not math.isnan(r[SCORE])] == [2]
    assert read_checkpoint(tmp_path / CHECKPOINT_NAME)["update"] == 4


def test_validation_changes_no_weight(server_address, tmp_path):
    plain = tiny_config()
    train(plain, tmp_path / "plain", [server_address], progress=False, max_updates=4)
    train(validated(every=2), tmp_path / "validated", [server_address], progress=False, max_updates=4)
    weights = [read_checkpoint(tmp_path / run / CHECKPOINT_NAME)["model"] for run in ("plain", "validated")]
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][name], weights[1][name]) for name in weights[0])


def test_resume_keeps_the_best_score(server_address, tmp_path):
    config = validated(every=2)
    train(config, tmp_path, [server_address], progress=False, max_updates=2)
    before = read_checkpoint(tmp_path / CHECKPOINT_NAME)["best_validation_score"]
    train(config, tmp_path, [server_address], resume=True, progress=False, max_updates=2)
    after = read_checkpoint(tmp_path / CHECKPOINT_NAME)
    best = read_checkpoint(tmp_path / BEST_NAME)
    assert after["best_validation_score"] >= before
    assert best["best_validation_score"] == after["best_validation_score"]


def test_an_unknown_validation_scenario_is_refused_before_anything_is_written(tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"validation.scenarios.nowhere: unknown .*known: basic, "):
        train(validated(scenarios={"nowhere": 4}), tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()
    args = ["--run-dir", str(tmp_path / "cli"), "--validation.every", "5"]
    args += ["--validation.scenarios", "{nowhere: 4}"]
    assert train_cli.main(args) == 2
    assert "validation.scenarios.nowhere" in capsys.readouterr().err
    assert not (tmp_path / "cli").exists()
