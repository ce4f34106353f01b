"""The paper's metrics: rates, EDP over successes, crowdedness histogram."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmnav_server.sim.metrics import MetricsRecorder, Outcome, empty_trials, summarize


def records(outcomes, travelled, shortest):
    trials = empty_trials(len(outcomes))
    trials["outcome"] = outcomes
    trials["travelled_distance"] = travelled
    trials["shortest_length"] = shortest
    return trials


def test_rates_and_edp_over_successes_only():
    trials = records(
        [Outcome.ARRIVED, Outcome.ARRIVED, Outcome.COLLIDED_AGENT, Outcome.COLLIDED_STATIC, Outcome.TIMEOUT],
        [12.0, 10.0, 3.0, 4.0, 99.0],
        [10.0, 10.0, 50.0, 50.0, 50.0],
    )
    s = summarize(trials)
    assert s.trials == 5
    assert s.success_rate == pytest.approx(0.4)
    assert s.collision_rate == pytest.approx(0.4)
    assert s.timeout_rate == pytest.approx(0.2)
    assert s.edp_mean == pytest.approx(0.1)  # (0.2 + 0.0) / 2
    assert s.edp_std == pytest.approx(0.1)


def test_no_trials_gives_nan_not_an_error():
    s = summarize(empty_trials())
    assert s.trials == 0 and math.isnan(s.success_rate) and math.isnan(s.edp_mean)


def test_no_success_gives_nan_edp():
    s = summarize(records([Outcome.TIMEOUT], [1.0], [1.0]))
    assert s.success_rate == 0.0 and math.isnan(s.edp_mean)


def test_recorder_accumulates_trials_and_crowdedness():
    rec = MetricsRecorder()
    rec.add(records([Outcome.ARRIVED], [5.0], [5.0]), np.array([0, 0, 2]))
    rec.add(empty_trials(), np.array([1, 4]))
    assert rec.trial_count == 1
    np.testing.assert_array_equal(rec.crowdedness, [2, 1, 1, 0, 1])
    assert rec.summary().success_rate == 1.0
