"""Policies for in-process evaluation: a trained checkpoint, or a built-in one."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.evaluation import EvaluationResult, evaluate
from swarmnav_server.sim.kinematics import agent_frame_to_world
from swarmnav_server.sim.orca import OrcaConfig
from swarmnav_server.sim.policies import AnyPolicy, VelocityPolicy, make_policy
from swarmnav_server.sim.scenario import Scenario
from swarmnav_server.sim.world import StepBatch, World

from .stacking import ObservationStack
from .worlds import trained_world_config


@dataclass(frozen=True)
class LoadedPolicy:
    """A policy with the world config it must be evaluated in.

    ``start()`` gives a fresh policy for one run of a world (checkpoint policies keep
    per-agent observation stacks; they have a ``trials_ended(rows)`` method).
    """

    name: str
    start: Callable[[], AnyPolicy]
    world_config: WorldConfig
    progress: list[dict]  # learning curve rows of a checkpoint (empty for built-ins)


def with_moves_masked(policy: LoadedPolicy, blocked: bool = False, contact: bool = False) -> LoadedPolicy:
    """``policy`` in its world config with ``mask_blocked_moves`` (a2 / a5 masked where they
    would hit a static obstacle) and / or ``mask_contact_moves`` (a0 / a2 / a5 masked where
    they could end in contact with another agent) turned on. Its name gains a suffix
    (`masked_suffix`) for each mask it was not trained with."""
    added = {
        "mask_blocked_moves": blocked and not policy.world_config.mask_blocked_moves,
        "mask_contact_moves": contact and not policy.world_config.mask_contact_moves,
    }
    if not any(added.values()):
        return policy
    config = policy.world_config.replace(**{name: True for name, on in added.items() if on})
    suffix = masked_suffix(added["mask_blocked_moves"], added["mask_contact_moves"])
    return replace(policy, name=f"{policy.name}, {suffix}", world_config=config)


def masked_suffix(blocked: bool, contact: bool) -> str:
    """"blocked moves masked", "contact moves masked" or "blocked and contact moves masked"."""
    kinds = [kind for kind, on in (("blocked", blocked), ("contact", contact)) if on]
    return f"{' and '.join(kinds)} moves masked"


def evaluate_policy(
    policy: LoadedPolicy,
    scenario: Scenario,
    agents: int,
    trials: int,
    worlds: int = 1,
    seed: int = 0,
    max_steps: int = 1_000_000,
) -> EvaluationResult:
    """The paper's protocol for ``policy`` in its own world config, with a fresh start."""
    act = policy.start()
    trials_ended = getattr(act, "trials_ended", None)
    return evaluate(act, scenario, agents, trials, policy.world_config, worlds, seed, max_steps, trials_ended)


def builtin_policy(name: str, seed: int = 0, orca: OrcaConfig | None = None) -> LoadedPolicy:
    """A built-in policy (`swarmnav_server.sim.policies`); ``orca`` sets ORCA's parameters."""
    return LoadedPolicy(name, lambda: make_policy(name, seed, orca), WorldConfig(), [])


class CheckpointPolicy:
    """A trained model acting on stacked observations: greedily (temperature 0) or by
    sampling softmax(logits / temperature)."""

    def __init__(self, model: Any, frame_stack: int, temperature: float, seed: int) -> None:
        import torch

        self.model, self.frame_stack, self.temperature = model, frame_stack, temperature
        self.generator = torch.Generator().manual_seed(seed)
        self._stack: ObservationStack | None = None
        self._restarted: np.ndarray | None = None

    def trials_ended(self, rows: np.ndarray) -> None:
        """The agents of ``rows`` start a new trial at the next call."""
        if self._restarted is not None:
            self._restarted[rows] = True

    def _act(self, observations: np.ndarray, action_mask: np.ndarray) -> np.ndarray:
        """The model's actions on the stacked ``observations`` (`ActorCritic.sample`)."""
        import torch

        if self._stack is None:
            self._stack = ObservationStack(len(observations), observations.shape[1], self.frame_stack)
            self._stack.restart(observations)
            self._restarted = np.zeros(len(observations), bool)
            inputs = self._stack.current()
        else:
            inputs = self._stack.push(observations, self._restarted)
            self._restarted[:] = False
        obs = torch.from_numpy(inputs)
        mask = torch.from_numpy(np.array(action_mask, dtype=bool))
        return self.model.sample(obs, mask, self.temperature, self.generator).numpy()

    def __call__(self, observations: np.ndarray, action_mask: np.ndarray) -> np.ndarray:
        return self._act(observations, action_mask)


class VelocityCheckpointPolicy(CheckpointPolicy, VelocityPolicy):
    """A trained Gaussian-head model: each agent moves by the mean velocity (temperature 0)
    or a sample with the std times the temperature; `World.step_velocities` clips it to v0.
    The model's velocities are in each agent's own frame, as on the wire in velocity mode."""

    def velocities(self, world: World, batch: StepBatch | None = None) -> np.ndarray:
        if batch is None:
            raise ValueError("batch: a trained policy needs the last step's observations")
        own = self._act(batch.observations, batch.action_mask).astype(np.float64).reshape(-1, 2)
        return agent_frame_to_world(own, world.headings.reshape(-1))


def trained_policy(model: Any, frame_stack: int, temperature: float, seed: int) -> CheckpointPolicy:
    """The in-process policy of a trained ``model``: its actions, or its velocities for a
    Gaussian head (`VelocityCheckpointPolicy`)."""
    kind = VelocityCheckpointPolicy if model.continuous else CheckpointPolicy
    return kind(model, frame_stack, temperature, seed)


def check_temperature(value: float) -> float:
    """``value`` if it is a finite number >= 0, else ValueError naming ``temperature``."""
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"temperature: must be a finite number >= 0, got {value!r}")
    return value


def checkpoint_policy(path: str | Path, temperature: float = 0.0, seed: int = 0) -> LoadedPolicy:
    """Load a trainer checkpoint (imports torch). Temperature 0 takes each agent's most
    probable action; T > 0 samples softmax(logits / T) (1 = the trained distribution)."""
    check_temperature(temperature)
    from .checkpoint import load_model, read_checkpoint

    payload = read_checkpoint(path)
    model, config = load_model(payload)
    name = f"{config.run.method} ({Path(path).name})"
    if temperature:
        name = f"{config.run.method} ({Path(path).name}, temperature {temperature:g})"
    return LoadedPolicy(
        name,
        lambda: trained_policy(model, config.model.frame_stack, temperature, seed),
        trained_world_config(config),
        payload.get("progress", []),
    )
