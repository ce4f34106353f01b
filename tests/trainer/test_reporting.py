"""Training figures from wire trial records, by the simulator's definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmnav import TRIAL_DTYPE, Outcome
from swarmnav_trainer.reporting import trial_metrics


def test_rates_and_edp_of_hand_made_records():
    trials = np.zeros(3, TRIAL_DTYPE)
    trials["shortest_length"] = [10.0, 5.0, 8.0]
    trials["travelled_distance"] = [12.0, 3.0, 1.0]
    trials["outcome"] = [Outcome.ARRIVED, Outcome.COLLIDED_AGENT, Outcome.TIMEOUT]
    figures = trial_metrics(trials, np.array([0.9, -0.5, -1.0], np.float32))
    assert figures["charts/trials"] == 3
    assert figures["charts/success_rate"] == pytest.approx(1 / 3)
    assert figures["charts/collision_rate"] == pytest.approx(1 / 3)
    assert figures["charts/edp"] == pytest.approx(0.2)  # (12 - 10) / 10, arrivals only
    assert figures["charts/trial_return"] == pytest.approx(-0.2, abs=1e-6)


def test_no_trials_gives_nan_figures():
    figures = trial_metrics(np.zeros(0, TRIAL_DTYPE), np.zeros(0, np.float32))
    assert figures["charts/trials"] == 0 and math.isnan(figures["charts/success_rate"])
