"""`FrameStack`: an env-to-module connector piece that stacks each trial's last k frames.

As the trainer's ``ObservationStack``: an agent's input is its last ``k`` observations,
oldest first, and at the start of a trial every frame is that trial's first observation
(RLlib's own ``FrameStackingEnvToModule`` pads with zeros and takes image-shaped boxes).

The stacked observation is written back into the episode (as RLlib's ``MeanStdFilter``
does), so the episodes that reach the learner already hold it: no learner connector is
needed, and each stack is built from the previous one (its last ``k - 1`` frames) whatever
the episode's lookback.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.env.single_agent_episode import SingleAgentEpisode

from .env import OBS_KEY

__all__ = ["FrameStack", "stacked_space"]


def stacked_space(space: gym.spaces.Dict, frames: int) -> gym.spaces.Dict:
    """``space`` with its ``observations`` box tiled ``frames`` times."""
    box = space[OBS_KEY]
    tiled = gym.spaces.Box(np.tile(box.low, frames), np.tile(box.high, frames), dtype=box.dtype)
    return gym.spaces.Dict({**space.spaces, OBS_KEY: tiled})


def _is_agent_space(space: gym.Space) -> bool:
    return isinstance(space, gym.spaces.Dict) and OBS_KEY in space.spaces


class FrameStack(ConnectorV2):
    """Stacks the last ``frames`` observations of each agent (each trial) into one.

    Args:
        input_observation_space, input_action_space: set by RLlib.
        frames: k >= 1, the stack's depth (1 = the current frame only).
    """

    def __init__(
        self,
        input_observation_space: gym.Space | None = None,
        input_action_space: gym.Space | None = None,
        *,
        frames: int = 3,
        **kwargs: Any,
    ) -> None:
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
            raise ValueError(f"frames: must be an integer >= 1, got {frames!r}")
        self.frames = frames
        super().__init__(input_observation_space, input_action_space, **kwargs)

    def recompute_output_observation_space(
        self, input_observation_space: gym.Space, input_action_space: gym.Space
    ) -> gym.Space:
        if _is_agent_space(input_observation_space):
            self._set_frame_space(input_observation_space)
            return self._stacked
        if isinstance(input_observation_space, gym.spaces.Dict):  # multi-agent: agent id -> space
            spaces = dict(input_observation_space.spaces)
            for agent, space in spaces.items():
                if _is_agent_space(space):
                    self._set_frame_space(space)
                    spaces[agent] = self._stacked
            return gym.spaces.Dict(spaces)
        return input_observation_space

    def _set_frame_space(self, space: gym.spaces.Dict) -> None:
        self.frame_size = int(space[OBS_KEY].shape[-1])
        self._stacked = stacked_space(space, self.frames)

    def __call__(
        self, *, rl_module: Any, batch: dict[str, Any], episodes: list[Any], **kwargs: Any
    ) -> Any:
        for episode in self.single_agent_episode_iterator(episodes):
            observation = episode.get_observations(-1)
            stacked = self.stack(observation, _previous(episode))
            if stacked is not observation:
                episode.set_observations(at_indices=-1, new_data=stacked)
            episode.observation_space = self._stacked
        return batch

    def stack(self, observation: dict[str, np.ndarray], previous: dict[str, np.ndarray] | None) -> Any:
        """``observation`` stacked (itself when k = 1 or when it is stacked already), given the
        stacked observation before it in the trial (None at the trial's first one)."""
        frame, size = observation[OBS_KEY], self.frame_size
        if self.frames == 1 or frame.shape[-1] == size * self.frames:
            return observation
        if previous is None or previous[OBS_KEY].shape[-1] != size * self.frames:
            frames = np.tile(frame, self.frames)  # a trial starts: its first frame k times
        else:
            frames = np.concatenate([previous[OBS_KEY][size:], frame])
        return {**observation, OBS_KEY: frames}


def _previous(episode: SingleAgentEpisode) -> dict[str, np.ndarray] | None:
    """The observation before the last one (from the lookback after a cut), or None at a
    trial's first observation."""
    data = episode.observations.data
    return data[-2] if len(data) >= 2 else None
