"""`TrialMetrics`: RLlib callbacks counting the trials that end, by outcome."""

from __future__ import annotations

from typing import Any

from ray.rllib.callbacks.callbacks import RLlibCallback

__all__ = ["TRIALS_KEY", "TrialMetrics"]

#: The env runners' metrics key of the counts: ``result["env_runners"]["swarmnav_trials"]``.
TRIALS_KEY = "swarmnav_trials"


class TrialMetrics(RLlibCallback):
    """Counts each ended trial under ``swarmnav_trials/<outcome>`` (arrived, collided,
    timeout, ...: `swarmnav.Outcome` names in lower case) and their total under
    ``swarmnav_trials/ended``, summed over the run (``lifetime_sum``)."""

    def on_episode_step(self, *, episode: Any, metrics_logger: Any = None, **kwargs: Any) -> None:
        if metrics_logger is None:
            return
        for info in episode.get_infos(-1).values():
            outcome = info.get("outcome") if isinstance(info, dict) else None
            if outcome is not None:
                metrics_logger.log_value((TRIALS_KEY, str(outcome).lower()), 1, reduce="lifetime_sum")
                metrics_logger.log_value((TRIALS_KEY, "ended"), 1, reduce="lifetime_sum")
