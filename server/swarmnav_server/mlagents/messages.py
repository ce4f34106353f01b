"""The ML-Agents messages of a swarmnav world: handshake, brain parameters, agent infos, actions.

A `StepBatch` becomes one behavior's list of AgentInfoProto, in Unity's order: first a
``done`` entry for each agent whose trial ended in the step (its final observation and
reward; ``max_step_reached`` for timeouts), then one entry for every agent that must
decide, in agent-id order (the re-initialised agents among them, with reward 0 and the
first observation of their new trial). Agents keep their id across trials, as Unity's
do, so an ended agent's id appears twice: done, then not done. mlagents_envs splits
the list on ``done`` into TerminalSteps and DecisionSteps, and answers with one action
per not-done entry, in list order, which is agent-id order.

In velocity mode (``WorldConfig.action_mode``) the behavior has no discrete branch but 2
continuous actions, (vx, vy) in the agent's frame in ML-Agents' range [-1, 1], times v0
(`read_velocities`), and its agent infos carry no action mask.
"""

from __future__ import annotations

import numpy as np

from ..sim.kinematics import ACTION_COUNT
from ..sim.world import StepBatch
from .proto import (
    agent_info_pb2,
    brain_parameters_pb2,
    capabilities_pb2,
    observation_pb2,
    unity_output_pb2,
    unity_rl_initialization_output_pb2,
    unity_rl_input_pb2,
    unity_rl_output_pb2,
)

COMMUNICATION_VERSION = "1.5.0"
ACADEMY_NAME = "swarmnav"
DIMENSION_NONE = 1  # DimensionProperty.NONE, what Unity's VectorSensor sends
STAY = 1  # a1, the stand-in for an action the agent may not take
VELOCITY_SIZE = 2  # (vx, vy): the continuous actions of velocity mode


def initialization_output(package_version: str) -> unity_output_pb2.UnityOutputProto:
    """The environment's first message: name, versions, capabilities."""
    return unity_output_pb2.UnityOutputProto(
        rl_initialization_output=unity_rl_initialization_output_pb2.UnityRLInitializationOutputProto(
            name=ACADEMY_NAME,
            communication_version=COMMUNICATION_VERSION,
            package_version=package_version,
            capabilities=capabilities_pb2.UnityRLCapabilitiesProto(baseRLCapabilities=True),
        )
    )


def brain_parameters(behavior_name: str, velocity: bool = False) -> brain_parameters_pb2.BrainParametersProto:
    """One discrete branch of the six actions (a0 .. a5), or in velocity mode 2 continuous
    actions."""
    if velocity:
        return brain_parameters_pb2.BrainParametersProto(
            brain_name=behavior_name,
            is_training=True,
            vector_action_size_deprecated=[VELOCITY_SIZE],
            vector_action_space_type_deprecated=1,  # continuous
            action_spec=brain_parameters_pb2.ActionSpecProto(num_continuous_actions=VELOCITY_SIZE),
        )
    return brain_parameters_pb2.BrainParametersProto(
        brain_name=behavior_name,
        is_training=True,
        vector_action_size_deprecated=[ACTION_COUNT],
        vector_action_space_type_deprecated=0,  # discrete
        action_spec=brain_parameters_pb2.ActionSpecProto(
            num_continuous_actions=0, num_discrete_actions=1, discrete_branch_sizes=[ACTION_COUNT]
        ),
    )


class AgentInfoWriter:
    """Writes StepBatches as the AgentInfo list of one behavior."""

    def __init__(
        self, behavior_name: str, observation_name: str, observation_size: int, velocity: bool = False
    ) -> None:
        self.behavior_name = behavior_name
        self._observation_name = observation_name
        self._shape = [observation_size]
        self._velocity = velocity  # continuous actions: no action masks

    def output(
        self, batch: StepBatch, side_channel: bytes = b"", announce: bool = False
    ) -> unity_output_pb2.UnityOutputProto:
        """The UnityOutputProto of ``batch``; ``announce`` adds the behavior's brain parameters."""
        infos = [
            self._info(int(agent), obs, float(reward), done=True, timeout=bool(timeout))
            for agent, obs, reward, timeout in zip(
                batch.terminal_agents, batch.terminal_observations, batch.terminal_rewards,
                batch.interrupted, strict=True,
            )
        ]  # fmt: skip
        unavailable = ~batch.action_mask
        masks = [row.tolist() for row in unavailable] if unavailable.any() else None
        for i, (agent, obs, reward) in enumerate(
            zip(batch.decision_agents, batch.observations, batch.rewards, strict=True)
        ):
            info = self._info(int(agent), obs, float(reward), done=False, timeout=False)
            if not self._velocity:
                info.action_mask.extend(masks[i] if masks is not None else [False] * ACTION_COUNT)
            infos.append(info)
        output = unity_output_pb2.UnityOutputProto(
            rl_output=unity_rl_output_pb2.UnityRLOutputProto(side_channel=side_channel)
        )
        output.rl_output.agentInfos[self.behavior_name].value.extend(infos)
        if announce:
            output.rl_initialization_output.brain_parameters.append(
                brain_parameters(self.behavior_name, self._velocity)
            )
        return output

    def _info(
        self, agent: int, obs: np.ndarray, reward: float, done: bool, timeout: bool
    ) -> agent_info_pb2.AgentInfoProto:
        observation = observation_pb2.ObservationProto(
            shape=self._shape,
            float_data=observation_pb2.ObservationProto.FloatData(data=obs.tolist()),
            dimension_properties=[DIMENSION_NONE],
            name=self._observation_name,
        )
        return agent_info_pb2.AgentInfoProto(
            reward=reward, done=done, max_step_reached=timeout, id=agent, observations=[observation]
        )


class ActionError(ValueError):
    """The actions cannot be matched to the agents that were asked to decide."""


def read_actions(
    rl_input: unity_rl_input_pb2.UnityRLInputProto,
    behavior_name: str,
    agent_count: int,
    action_mask: np.ndarray,
) -> tuple[np.ndarray, int]:
    """One action per deciding agent (agent-id order), and how many were replaced by a1.

    An action out of [0, 6), or one the agent's mask forbids (a0 in pure-RL mode), is
    replaced by a1 (stay); a behavior left out of the map means a1 for everyone.

    Raises:
        ActionError: the behavior's list does not hold one action per deciding agent.
    """
    if behavior_name not in rl_input.agent_actions:
        return np.full(agent_count, STAY, dtype=np.int64), agent_count
    entries = rl_input.agent_actions[behavior_name].value
    if len(entries) != agent_count:
        raise ActionError(
            f"agent_actions[{behavior_name!r}]: {len(entries)} actions for {agent_count} deciding agents"
        )
    actions = np.fromiter(
        (e.discrete_actions[0] if len(e.discrete_actions) == 1 else -1 for e in entries),
        dtype=np.int64, count=agent_count,
    )  # fmt: skip
    bad = (actions < 0) | (actions >= ACTION_COUNT)
    bad[~bad] = ~action_mask[~bad, actions[~bad]]
    actions[bad] = STAY
    return actions, int(bad.sum())


def read_velocities(
    rl_input: unity_rl_input_pb2.UnityRLInputProto, behavior_name: str, agent_count: int, speed: float
) -> tuple[np.ndarray, int]:
    """Velocity mode: one (vx, vy) per deciding agent (agent-id order), in the agent's frame,
    from its continuous actions times ``speed`` (v0: ML-Agents' range [-1, 1] spans
    [-v0, v0]; the world scales a longer vector down to v0); and how many were replaced.

    An entry without exactly 2 finite continuous actions is replaced by (0, 0) (stay); a
    behavior left out of the map means (0, 0) for everyone.

    Raises:
        ActionError: the behavior's list does not hold one action per deciding agent.
    """
    if behavior_name not in rl_input.agent_actions:
        return np.zeros((agent_count, VELOCITY_SIZE)), agent_count
    entries = rl_input.agent_actions[behavior_name].value
    if len(entries) != agent_count:
        raise ActionError(
            f"agent_actions[{behavior_name!r}]: {len(entries)} actions for {agent_count} deciding agents"
        )
    velocities = np.full((agent_count, VELOCITY_SIZE), np.nan)
    for row, entry in zip(velocities, entries, strict=True):
        if len(entry.continuous_actions) == VELOCITY_SIZE:
            row[:] = entry.continuous_actions
    bad = ~np.isfinite(velocities).all(axis=1)
    velocities[bad] = 0.0
    return velocities * speed, int(bad.sum())
