"""PNG figures of an evaluation: trajectories, crowdedness histograms, learning curve."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402
from swarmnav_server.sim.layout import Layout  # noqa: E402


def draw_layout(axes: plt.Axes, layout: Layout) -> None:
    """The arena's border and its obstacles, under whatever is drawn next."""
    axes.add_patch(Polygon(layout.border(), closed=True, fill=False, edgecolor="black", linewidth=1.5))
    for obstacle in layout.obstacles:
        axes.add_patch(Polygon(obstacle, closed=True, facecolor="0.6", edgecolor="0.3"))


def plot_trajectories(
    path: Path, layout: Layout, positions: np.ndarray, restarts: np.ndarray, title: str
) -> None:
    """Paths of every agent of one world over an episode.

    Args:
        positions: [steps, N, 2] centres after each step.
        restarts: [steps, N] bool, True where the agent's trial ended at that step (its
            path is cut there, as it is re-initialised elsewhere).
    """
    figure, axes = plt.subplots(figsize=(7, 7))
    h = layout.half_size
    draw_layout(axes, layout)
    colours = plt.get_cmap("tab20")
    for agent in range(positions.shape[1]):
        cuts = np.flatnonzero(restarts[:, agent]) + 1
        for piece in np.split(positions[:, agent], cuts):
            if len(piece) > 1:
                axes.plot(piece[:, 0], piece[:, 1], linewidth=0.7, color=colours(agent % 20))
        ends = positions[restarts[:, agent], agent]
        axes.scatter(ends[:, 0], ends[:, 1], s=6, color="black", zorder=3)
    axes.set_xlim(-h * 1.02, h * 1.02)
    axes.set_ylim(-h * 1.02, h * 1.02)
    axes.set_aspect("equal")
    axes.set_title(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_crowdedness(path: Path, histograms: Sequence[tuple[int, np.ndarray]], title: str) -> None:
    """One histogram per N of how many agents each agent sees per step (paper Fig. crowdness)."""
    figure, axes = plt.subplots(1, len(histograms), figsize=(3.2 * len(histograms), 3), squeeze=False)
    for ax, (agents, counts) in zip(axes[0], histograms, strict=True):
        share = counts / max(counts.sum(), 1)
        ax.bar(np.arange(len(share)), share, width=0.9)
        ax.set_title(f"N = {agents}")
        ax.set_xlabel("agents seen")
    axes[0][0].set_ylabel("share of agent-steps")
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def mixture_scenarios(progress: Sequence[dict]) -> list[str]:
    """The scenarios a mixture run reported per-scenario figures for (``scenario/S/success``)."""
    keys = progress[-1].keys() if progress else ()
    return sorted(
        {key.split("/")[1] for key in keys if key.startswith("scenario/") and key.endswith("/success")}
    )


def plot_learning_curve(path: Path, progress: Sequence[dict], title: str) -> None:
    """Success and collision rate and mean trial return against agent-steps; for a run on a
    mixture, a third panel with each scenario's success, collision and timeout rates."""
    steps = np.array([row["agent_steps"] for row in progress], dtype=float)
    scenarios = mixture_scenarios(progress)
    figure, panels = plt.subplots(1, 3 if scenarios else 2, figsize=(15 if scenarios else 10, 3.5))
    rates, returns = panels[0], panels[1]
    for key, label in (("charts/success_rate", "success"), ("charts/collision_rate", "collision")):
        rates.plot(steps, [row[key] for row in progress], label=label)
    rates.set_xlabel("agent-steps")
    rates.set_ylim(0, 1)
    rates.legend()
    returns.plot(steps, [row["charts/trial_return"] for row in progress])
    returns.set_xlabel("agent-steps")
    returns.set_ylabel("mean trial return")
    if scenarios:
        per = panels[2]
        for index, name in enumerate(scenarios):
            colour = f"C{index}"
            for figure_name, style in (("success", "-"), ("collision", "--"), ("timeout", ":")):
                values = [float(row.get(f"scenario/{name}/{figure_name}", np.nan)) for row in progress]
                per.plot(steps, values, style, color=colour, label=f"{name} {figure_name}")
        per.set_xlabel("agent-steps")
        per.set_ylim(0, 1)
        per.set_title("per scenario: success, collision (dashed), timeout (dotted)", fontsize=9)
        per.legend(fontsize=7)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
