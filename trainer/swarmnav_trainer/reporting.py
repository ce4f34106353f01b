"""Training logs: TensorBoard scalars, a CSV of every update, a terminal progress bar."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from swarmnav_server.sim.metrics import summarize

PROGRESS_NAME = "progress.csv"

#: Figures shown on the progress bar, with their short labels.
BAR_FIGURES = {
    "charts/success_rate": "succ",
    "charts/collision_rate": "coll",
    "charts/edp": "edp",
    "charts/trial_return": "ret",
    "charts/agent_steps_per_s": "sps",
}


def trial_metrics(trials: np.ndarray, returns: np.ndarray) -> dict[str, float]:
    """Success / collision rate, EDP and mean return of ``trials`` (swarmnav.TRIAL_DTYPE),
    by the simulator's own definitions (`swarmnav_server.sim.metrics.summarize`)."""
    summary = summarize(trials)
    return {
        "charts/trials": summary.trials,
        "charts/success_rate": summary.success_rate,
        "charts/collision_rate": summary.collision_rate,
        "charts/edp": summary.edp_mean,
        "charts/trial_return": float(returns.mean()) if len(returns) else float("nan"),
    }


#: Without a bar (``--no-progress``, container logs), one line per this many updates.
LINE_EVERY = 10


class Reporter:
    """Writes each update's figures to TensorBoard (``tb/``), ``progress.csv`` and a bar
    (``progress=True``), a plain line every `LINE_EVERY` updates on stdout
    (``progress="lines"``: logs, containers) or neither (``False``)."""

    def __init__(
        self,
        run_dir: Path,
        total_steps: int,
        start_steps: int,
        progress: bool | Literal["lines"],
        history: list[dict[str, Any]],
    ) -> None:
        from torch.utils.tensorboard import SummaryWriter  # tensorboard is imported only when training

        self.writer = SummaryWriter(str(run_dir / "tb"))
        self.csv_path = run_dir / PROGRESS_NAME
        self.history = list(history)  # rows of the updates before this process (from the checkpoint)
        self._csv_fields: list[str] | None = None
        if self.history:
            self._csv_fields = list(self.history[0])
            with self.csv_path.open("w", newline="", encoding="utf-8") as file:
                writer = csv.DictWriter(file, fieldnames=self._csv_fields, extrasaction="ignore")
                writer.writeheader()
                writer.writerows(self.history)
        self.bar = None
        self.lines = progress == "lines"
        if progress is True:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total_steps, initial=start_steps, unit="agent-step", unit_scale=True, dynamic_ncols=True
            )
        self._last_steps = start_steps
        self._total_steps = total_steps

    def log(self, update: int, agent_steps: int, figures: dict[str, float]) -> None:
        row = {"update": update, "agent_steps": agent_steps, **figures}
        self.history.append(row)
        for key, value in figures.items():
            if not (isinstance(value, float) and math.isnan(value)):
                self.writer.add_scalar(key, value, agent_steps)
        self._append_csv(row)
        if self.bar is not None:
            self.bar.update(agent_steps - self._last_steps)
            self.bar.set_postfix(
                {label: f"{figures[key]:.3g}" for key, label in BAR_FIGURES.items()}, refresh=False
            )
        elif self.lines and update % LINE_EVERY == 0:
            shown = " ".join(f"{label} {figures[key]:.3g}" for key, label in BAR_FIGURES.items())
            print(f"update {update}: {agent_steps:,}/{self._total_steps:,} agent-steps, {shown}", flush=True)
        self._last_steps = agent_steps

    def _append_csv(self, row: dict[str, Any]) -> None:
        new = self._csv_fields is None
        if new:
            self._csv_fields = list(row)
        with self.csv_path.open("w" if new else "a", newline="", encoding="utf-8") as file:
            writer = csv.DictWriter(file, fieldnames=self._csv_fields, extrasaction="ignore")
            if new:
                writer.writeheader()
            writer.writerow(row)

    def close(self) -> None:
        self.writer.close()
        if self.bar is not None:
            self.bar.close()


def read_progress(path: Path) -> list[dict[str, float]]:
    """Rows of a ``progress.csv`` as floats (empty cells as NaN)."""
    with path.open(newline="", encoding="utf-8") as file:
        return [
            {k: float(v) if v != "" else math.nan for k, v in row.items()} for row in csv.DictReader(file)
        ]
