"""Rendered episodes: one world of a policy's run as an animated GIF (or one PNG frame).

`record` steps a fresh `World` under a policy and keeps, per step, what a frame shows:
positions, headings, goals and last actions of one world's agents, and where trials
ended. `render` draws that with matplotlib, in the browser viewer's colours (agents
coloured by their last action), and writes a GIF with Pillow, or the last frame as PNG.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from swarmnav_server.sim.kinematics import ACTION_NAMES  # noqa: E402
from swarmnav_server.sim.layout import Layout  # noqa: E402
from swarmnav_server.sim.metrics import Outcome  # noqa: E402
from swarmnav_server.sim.policies import VelocityPolicy  # noqa: E402
from swarmnav_server.sim.scenario import Scenario  # noqa: E402
from swarmnav_server.sim.world import World  # noqa: E402

from .plots import draw_layout  # noqa: E402
from .policies import LoadedPolicy  # noqa: E402

#: The viewer's colours (static/viewer.js): a0 navigate, a1 stay, a2 forward, a3 left, a4 right, a5 back.
ACTION_COLOURS = ("#1f77b4", "#8c8c8c", "#2ca02c", "#ff7f0e", "#9467bd", "#d62728")
END_MARK_STEPS = 12  # a trial's end stays marked for this many steps
FORMATS = (".gif", ".png")


@dataclass(frozen=True)
class Episode:
    """One world's agents over ``steps`` steps of a run (index t = after step t + 1)."""

    layout: Layout
    agent_radius: float
    positions: np.ndarray  # float32 (T, N, 2)
    headings: np.ndarray  # float32 (T, N)
    goals: np.ndarray  # float32 (T, N, 2)
    actions: np.ndarray  # int8 (T, N)
    ends: np.ndarray  # (E,) records: step, agent, x, y, outcome
    title: str

    @property
    def steps(self) -> int:
        return len(self.positions)


END_DTYPE = np.dtype([("step", np.int32), ("agent", np.int32), ("x", np.float32), ("y", np.float32),
                      ("outcome", np.int8)])  # fmt: skip


def record(
    policy: LoadedPolicy, scenario: Scenario, agents: int, steps: int, world: int = 0, worlds: int = 1,
    seed: int = 0,
) -> Episode:  # fmt: skip
    """Run ``policy`` for ``steps`` steps from a fresh reset and keep world ``world``'s frames."""
    if not 0 <= world < worlds:
        raise ValueError(f"--render-world: must be in [0, {worlds}), got {world}")
    sim = World(scenario, policy.world_config, agent_count=agents, world_count=worlds, seed=seed)
    batch = sim.reset()
    act = policy.start()
    trials_ended = getattr(act, "trials_ended", None)
    n = sim.agent_count
    rows = slice(world * n, (world + 1) * n)
    positions = np.zeros((steps, n, 2), np.float32)
    headings = np.zeros((steps, n), np.float32)
    goals = np.zeros((steps, n, 2), np.float32)
    actions = np.zeros((steps, n), np.int8)
    ends = []
    for t in range(steps):
        before = sim.positions[world].copy()
        if isinstance(act, VelocityPolicy):  # drawn in a0's colour: it heads along the path too
            batch, chosen = sim.step_velocities(act.velocities(sim)), np.zeros(len(sim.velocity), np.int64)
        else:
            chosen = act(batch.observations, batch.action_mask)
            batch = sim.step(chosen)
        trials = batch.trials
        if trials_ended is not None and len(trials):
            trials_ended(trials["agent_id"])
        positions[t], headings[t] = sim.positions[world], sim.headings[world]
        goals[t], actions[t] = sim.goals[rows], np.asarray(chosen)[rows]
        for record_ in trials[trials["agent_id"] // n == world]:
            a = int(record_["agent_id"]) % n  # where the trial ended: the step's start, within one v0
            ends.append((t, a, before[a, 0], before[a, 1], record_["outcome"]))
    title = f"{policy.name} · {scenario.name} · N={n}" + (f" · world {world}" if worlds > 1 else "")
    return Episode(
        sim.layouts[world], sim.config.agent_radius, positions, headings, goals, actions,
        np.array(ends, dtype=END_DTYPE), title,
    )  # fmt: skip


def render(episode: Episode, path: str | Path, fps: int = 20, every: int = 1, dpi: int = 72) -> Path:
    """Draw ``episode`` into ``path``: a GIF of every ``every``-th step at ``fps``, or (.png)
    its last step."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"--render: {path}: the file must end in .gif or .png")
    figure, axes = plt.subplots(figsize=(5.6, 6.0))
    h = episode.layout.half_size
    draw_layout(axes, episode.layout)
    axes.set_xlim(-h * 1.02, h * 1.02)
    axes.set_ylim(-h * 1.02, h * 1.02)
    axes.set_aspect("equal")
    axes.set_xticks([])
    axes.set_yticks([])
    for spine in axes.spines.values():  # the arena's border is drawn already
        spine.set_visible(False)
    title = axes.set_title(f"{episode.title}\nstep", fontsize=10)
    # Marker sizes in points², from the agent radius in data units at this figure size.
    figure.tight_layout(rect=(0, 0.07, 1, 1))
    box = axes.get_window_extent()
    points_per_unit = box.width / figure.dpi * 72 / (2.04 * h)
    radius_pt = max(episode.agent_radius * points_per_unit, 1.6)
    goals = axes.scatter(
        [], [], marker="x", s=(1.6 * radius_pt) ** 2, linewidths=0.8, color="#c62828", alpha=0.5
    )
    headings = LineCollection([], colors="black", linewidths=0.7)
    axes.add_collection(headings)
    agents = axes.scatter([], [], s=(2 * radius_pt) ** 2, linewidths=0, zorder=3)
    ends = axes.scatter([], [], s=(3.2 * radius_pt) ** 2, facecolors="none", linewidths=1.2, zorder=4)
    legend = [
        Line2D([], [], marker="o", linestyle="", color=colour, label=f"a{i} {name}", markersize=5)
        for i, (name, colour) in enumerate(zip(ACTION_NAMES, ACTION_COLOURS, strict=True))
    ]
    figure.legend(handles=legend, loc="lower center", ncol=3, fontsize=7, frameon=False)
    colours = np.array([matplotlib.colors.to_rgba(c) for c in ACTION_COLOURS])
    outcome_colour = {int(Outcome.ARRIVED): "#2e7d32", int(Outcome.COLLIDED_AGENT): "#e53935",
                      int(Outcome.COLLIDED_STATIC): "#6d4c41", int(Outcome.TIMEOUT): "#fbc02d"}  # fmt: skip
    arrived = np.cumsum(np.bincount(episode.ends["step"][episode.ends["outcome"] == Outcome.ARRIVED],
                                    minlength=episode.steps))  # fmt: skip
    ended = np.cumsum(np.bincount(episode.ends["step"], minlength=episode.steps))

    def draw(t: int) -> tuple:
        pos, head = episode.positions[t], episode.headings[t]
        agents.set_offsets(pos)
        agents.set_facecolors(colours[episode.actions[t]])
        tip = pos + 2.2 * episode.agent_radius * np.stack([np.cos(head), np.sin(head)], axis=1)
        headings.set_segments(np.stack([pos, tip], axis=1))
        goals.set_offsets(episode.goals[t])
        recent = episode.ends[(episode.ends["step"] <= t) & (episode.ends["step"] > t - END_MARK_STEPS)]
        ends.set_offsets(np.stack([recent["x"], recent["y"]], axis=1) if len(recent) else np.zeros((0, 2)))
        ends.set_edgecolors([outcome_colour[int(o)] for o in recent["outcome"]] or "none")
        title.set_text(
            f"{episode.title}\nstep {t + 1} · trials ended {ended[t]} · arrived {arrived[t]}"
        )
        return agents, headings, goals, ends, title

    try:
        if path.suffix.lower() == ".png":
            draw(episode.steps - 1)
            figure.savefig(path, dpi=dpi)
        else:
            frames = range(every - 1, episode.steps, every)
            animation = FuncAnimation(figure, draw, frames=frames, blit=False)
            animation.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    finally:
        plt.close(figure)
    return path
