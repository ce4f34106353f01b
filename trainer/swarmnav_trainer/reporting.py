"""Training logs: TensorBoard scalars, a CSV of every update, a terminal progress bar."""

from __future__ import annotations

import csv
import math
import sys
import time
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


def clock(seconds: float) -> str:
    """``seconds`` as H:MM:SS, as the lines and the final summary print the run's wall time."""
    minutes, secs = divmod(round(seconds), 60)
    return f"{minutes // 60}:{minutes % 60:02d}:{secs:02d}"


class Reporter:
    """Writes each update's figures to TensorBoard (``tb/``), ``progress.csv`` and a bar
    (``progress=True``), a plain line every `LINE_EVERY` updates on stdout
    (``progress="lines"``: logs, containers) or neither (``False``).

    Its clock is the whole run's: it starts at ``start_elapsed_s`` (the wall time of the
    sessions before this one, from the checkpoint), so after ``--resume`` the bar's elapsed
    time and average rate, and the lines' time, count the run from its first update.
    """

    def __init__(
        self,
        run_dir: Path,
        total_steps: int,
        start_steps: int,
        progress: bool | Literal["lines"],
        history: list[dict[str, Any]],
        start_elapsed_s: float = 0.0,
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
        self._started = time.perf_counter() - start_elapsed_s
        self.bar = None
        self.quiet = progress is False
        self.lines = progress == "lines"
        if progress is True:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total_steps, initial=start_steps, unit="agent-step", unit_scale=True, dynamic_ncols=True
            )
            # the whole run's clock and rate: tqdm counts from its own start and from `initial`
            self.bar.start_t -= start_elapsed_s
            self.bar.initial = 0
            self.bar.refresh()
        self._last_steps = start_steps
        self._total_steps = total_steps

    def elapsed(self) -> float:
        """Wall time of the run so far, in seconds, over every session."""
        return time.perf_counter() - self._started

    def note(self, message: str) -> None:
        """One line on stderr, above the bar if there is one (nothing when ``progress=False``)."""
        if self.bar is not None:
            self.bar.write(message, file=sys.stderr)
        elif not self.quiet:
            print(message, file=sys.stderr, flush=True)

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
            steps = f"{agent_steps:,}/{self._total_steps:,} agent-steps"
            print(f"update {update}: {steps}, {shown}, {clock(self.elapsed())} elapsed", flush=True)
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
