"""Training on a mixture of scenarios: each session's draw at a reset, and per-scenario figures.

The protocol has one scenario and one N per session (its W worlds share them), so the
unit of the draw is the session: at every reset each session draws a scenario of
``env.mixture`` by weight and its N uniformly from that entry's range. The draw is a
function of (run seed, update, session index) alone, so a run is reproducible and
``--resume`` draws what the run it continues would have drawn.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from swarmnav import TRIAL_DTYPE
from swarmnav_server.sim.metrics import summarize
from swarmnav_server.sim.scenario import builtin_scenarios

from .config import ConfigError, EnvConfig, MixtureEntry, mixture_entries

MIXTURE_STREAM = 0x6D6978  # keeps the draws' random stream apart from any other seeded by the run seed


@dataclass(frozen=True)
class Draw:
    """What one session is reset with: a scenario name and N agents per world."""

    scenario: str
    agents: int


def draw(env: EnvConfig, run_seed: int, update: int, session: int) -> Draw:
    """The scenario and N of ``session`` at its reset after ``update`` updates.

    Without a mixture: ``env.scenario`` and ``env.agents``.
    """
    entries = mixture_entries(env)
    if not entries:
        return Draw(env.scenario, env.agents)
    return draw_from(entries, run_seed, update, session)


def draw_from(entries: list[MixtureEntry], run_seed: int, update: int, session: int) -> Draw:
    """One draw from ``entries``, seeded by (run seed, update, session) only."""
    rng = np.random.default_rng([MIXTURE_STREAM, run_seed, update, session])
    weights = np.array([entry.weight for entry in entries])
    cumulative = np.cumsum(weights) / weights.sum()
    index = min(int(np.searchsorted(cumulative, rng.random(), side="right")), len(entries) - 1)
    entry = entries[index]
    low, high = entry.agents
    return Draw(entry.scenario, int(rng.integers(low, high + 1)))


def check_scenarios(env: EnvConfig) -> None:
    """Refuse a mixture naming a scenario that is not a built-in one, listing those there are."""
    entries = mixture_entries(env)
    if not entries:
        return
    known = sorted(builtin_scenarios())
    for entry in entries:
        if entry.scenario not in known:
            raise ConfigError(f"env.mixture.{entry.scenario}: unknown scenario (known: {', '.join(known)})")


#: Figures of each mixture scenario S, as ``scenario/S/<name>``.
SCENARIO_FIGURES = ("trials", "success", "collision", "timeout", "sessions")


class ScenarioWindow:
    """Per-scenario outcomes of the trials that ended over the last ``updates`` updates
    (the window of ``charts/success_rate``), and how many sessions drew each scenario in
    the latest update."""

    def __init__(self, names: list[str], updates: int = 50) -> None:
        self.names = names
        self._window: deque[dict[str, np.ndarray]] = deque(maxlen=updates)
        self._sessions: dict[str, int] = dict.fromkeys(names, 0)

    def add(self, trials: list[np.ndarray], sessions: list[int], scenarios: list[str]) -> None:
        """One update's trials: ``trials[i]`` ended in session ``sessions[i]``, which was reset
        with ``scenarios[sessions[i]]``."""
        ended: dict[str, list[np.ndarray]] = {name: [] for name in self.names}
        for chunk, session in zip(trials, sessions, strict=True):
            ended[scenarios[session]].append(chunk)
        empty = np.zeros(0, TRIAL_DTYPE)
        self._window.append({name: np.concatenate(c) if c else empty for name, c in ended.items()})
        self._sessions = {name: scenarios.count(name) for name in self.names}

    def figures(self) -> dict[str, float]:
        """``scenario/S/trials``, ``success``, ``collision``, ``timeout`` (rates over the
        window; NaN without trials) and ``sessions`` (drawn in the latest update)."""
        figures: dict[str, float] = {}
        for name in self.names:
            ended = [update[name] for update in self._window] or [np.zeros(0, TRIAL_DTYPE)]
            summary = summarize(np.concatenate(ended))
            figures[f"scenario/{name}/trials"] = float(summary.trials)
            figures[f"scenario/{name}/success"] = summary.success_rate
            figures[f"scenario/{name}/collision"] = summary.collision_rate
            figures[f"scenario/{name}/timeout"] = summary.timeout_rate
            figures[f"scenario/{name}/sessions"] = float(self._sessions[name])
        return figures
