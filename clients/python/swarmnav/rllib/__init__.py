"""RLlib (Ray's new API stack) on swarmnav: a multi-agent env over the client, a frame-stack
connector, the paper's masked actor-critic as an RLModule, and a PPO config that wires them.

Needs ``ray[rllib]`` and torch (see docs/rllib.md); ``import swarmnav`` never imports ray.
"""

from __future__ import annotations

try:
    import ray.rllib  # noqa: F401
except ImportError as error:  # pragma: no cover - the message is the point
    raise ImportError(
        "swarmnav.rllib needs ray[rllib] and torch: pip install 'ray[rllib]' torch (docs/rllib.md)"
    ) from error

from .callbacks import TRIALS_KEY, TrialMetrics
from .config import POLICY_ID, ppo_config
from .connectors import FrameStack, stacked_space
from .env import MASK_KEY, OBS_KEY, SwarmnavMultiAgentEnv, agent_name, parse_agent_name
from .module import MODEL_DEFAULTS, SwarmnavPPOModule

__all__ = [
    "MASK_KEY",
    "MODEL_DEFAULTS",
    "OBS_KEY",
    "POLICY_ID",
    "TRIALS_KEY",
    "FrameStack",
    "SwarmnavMultiAgentEnv",
    "SwarmnavPPOModule",
    "TrialMetrics",
    "agent_name",
    "parse_agent_name",
    "ppo_config",
    "stacked_space",
]
