"""Trajectory assembly from hand-made DecisionSteps / TerminalSteps."""

from __future__ import annotations

import numpy as np
import pytest
from swarmnav import DecisionSteps, TerminalSteps
from swarmnav_trainer.rollout import transition_results


def decisions(ids, rewards) -> DecisionSteps:
    n = len(ids)
    return DecisionSteps(
        agent_id=np.array(ids, np.int32),
        obs=np.zeros((n, 3), np.float32),
        reward=np.array(rewards, np.float32),
        action_mask=np.ones((n, 6), bool),
    )


def terminals(ids, rewards, interrupted) -> TerminalSteps:
    n = len(ids)
    return TerminalSteps(
        agent_id=np.array(ids, np.int32),
        obs=np.zeros((n, 3), np.float32),
        reward=np.array(rewards, np.float32),
        outcome=np.array([4 if i else 2 for i in interrupted], np.int8),
        interrupted=np.array(interrupted, bool),
    )


def test_agents_in_both_lists_close_their_transition_from_terminal_steps():
    # agents 1 and 3 ended their trials and were re-initialised: their DecisionSteps
    # reward is 0 and their last transition takes the TerminalSteps reward
    decision = decisions([0, 1, 2, 3], [0.1, 0.0, 0.2, 0.0])
    terminal = terminals([1, 3], [-0.5, 0.3], interrupted=[False, True])
    rewards, dones = transition_results(decision, terminal, np.array([9.0, 2.0], np.float32), gamma=0.5)
    # a collision (agent 1) is terminal: no bootstrap, whatever its value;
    # a timeout (agent 3) bootstraps: 0.3 + 0.5 · V(final obs) = 0.3 + 0.5 · 2
    assert rewards == pytest.approx([0.1, -0.5, 0.2, 1.3])
    assert dones.tolist() == [False, True, False, True]


def test_no_terminal_agents_means_rewards_pass_through():
    decision = decisions([5, 6], [0.25, -0.1])
    rewards, dones = transition_results(decision, terminals([], [], []), np.zeros(0, np.float32), 0.99)
    assert rewards == pytest.approx([0.25, -0.1]) and not dones.any()


def test_a_terminal_agent_missing_from_decision_steps_is_refused():
    with pytest.raises(ValueError, match="agent 7"):
        transition_results(decisions([0, 1], [0, 0]), terminals([7], [1.0], [False]), np.zeros(1), 0.99)
