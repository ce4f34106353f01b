"""The paper's test tables (Qiu, Tables 2–4) and ours beside them.

``PAPER`` holds the figures printed in the paper, keyed by scenario and N;
:func:`markdown` prints the paper's rows beside ours (``swarmnav-tables`` measures them).
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmnav_server.sim.metrics import summarize
from swarmnav_server.sim.scenario import resolve_scenario

from .policies import LoadedPolicy, evaluate_policy


@dataclass(frozen=True)
class PaperRow:
    success: float
    edp_mean: float
    edp_std: float | None  # Table 4 prints the mean only
    collision: float


# scenario, N, method, success rate, EDP mean, EDP std, collision rate, as printed in the paper
# (Tables 2-4; Table 4 prints no EDP std; "<0.001" is written 0.001).
PAPER_ROWS: tuple[tuple[str, int, str, float, float, float | None, float], ...] = (
    ("basic", 40, "pure RL", 0.983, 0.573, 0.236, 0.016),
    ("basic", 40, "4 FC", 0.984, 0.516, 0.218, 0.015),
    ("basic", 40, "8 FC", 0.983, 0.545, 0.246, 0.016),
    ("basic", 80, "pure RL", 0.963, 0.877, 0.3252, 0.036),
    ("basic", 80, "4 FC", 0.971, 0.652, 0.281, 0.028),
    ("basic", 80, "8 FC", 0.961, 0.701, 0.2933, 0.038),
    ("basic", 120, "pure RL", 0.898, 0.987, 0.477, 0.093),
    ("basic", 120, "4 FC", 0.951, 0.854, 0.403, 0.047),
    ("basic", 120, "8 FC", 0.921, 0.866, 0.425, 0.077),
    ("basic", 160, "pure RL", 0.732, 1.132, 0.532, 0.138),
    ("basic", 160, "4 FC", 0.862, 1.054, 0.456, 0.136),
    ("basic", 160, "8 FC", 0.86, 0.991, 0.481, 0.137),
    ("basic", 200, "pure RL", 0.532, 1.232, 0.738, 0.249),
    ("basic", 200, "4 FC", 0.831, 1.126, 0.653, 0.167),
    ("basic", 200, "8 FC", 0.783, 1.103, 0.689, 0.211),
    ("cross_road", 40, "pure RL", 0.999, 0.676, 0.276, 0.001),
    ("cross_road", 40, "4 FC", 0.999, 0.567, 0.245, 0.001),
    ("cross_road", 40, "8 FC", 0.999, 0.595, 0.265, 0.001),
    ("cross_road", 80, "pure RL", 0.921, 1.021, 0.323, 0.053),
    ("cross_road", 80, "4 FC", 0.999, 0.759, 0.293, 0.001),
    ("cross_road", 80, "8 FC", 0.999, 0.756, 0.301, 0.001),
    ("cross_road", 120, "pure RL", 0.865, 1.352, 0.501, 0.082),
    ("cross_road", 120, "4 FC", 0.992, 0.861, 0.412, 0.007),
    ("cross_road", 120, "8 FC", 0.973, 0.959, 0.454, 0.025),
    ("cross_road", 160, "pure RL", 0.742, 1.932, 0.572, 0.142),
    ("cross_road", 160, "4 FC", 0.945, 1.03, 0.478, 0.054),
    ("cross_road", 160, "8 FC", 0.923, 1.054, 0.492, 0.071),
    ("cross_road", 200, "pure RL", 0.632, 2.214, 0.784, 0.232),
    ("cross_road", 200, "4 FC", 0.914, 1.171, 0.677, 0.085),
    ("cross_road", 200, "8 FC", 0.889, 1.17, 0.709, 0.109),
    ("four_wall", 30, "pure RL", 0.329, 2.313, None, 0.36),
    ("four_wall", 30, "4 FC", 0.969, 1.177, None, 0.03),
    ("random_obstacle", 80, "pure RL", 0.623, 1.951, None, 0.268),
    ("random_obstacle", 80, "4 FC", 0.999, 0.833, None, 0.001),
    ("random_obstacle", 120, "pure RL", 0.432, 2.003, None, 0.377),
    ("random_obstacle", 120, "4 FC", 0.96, 1.051, None, 0.039),
    ("circle_transport", 20, "pure RL", 0.999, 1.31, None, 0.001),
    ("circle_transport", 20, "4 FC", 0.999, 0.893, None, 0.001),
)

#: (scenario, N) → method → the paper's figures.
PAPER: dict[tuple[str, int], dict[str, PaperRow]] = {}
for _scenario, _n, _method, *_figures in PAPER_ROWS:
    PAPER.setdefault((_scenario, _n), {})[_method] = PaperRow(*_figures)


def measure(policy: LoadedPolicy, scenario: str, agents: int, trials: int, seed: int, max_steps: int) -> dict:
    """The row of ``policy`` at N = ``agents``: steps run, trials counted, the paper's figures."""
    return measure_with_first(policy, scenario, agents, trials, trials, seed, max_steps)[0]


def measure_with_first(
    policy: LoadedPolicy, scenario: str, agents: int, trials: int, first: int, seed: int, max_steps: int
) -> tuple[dict, dict]:
    """`measure`'s row for ``trials`` trials, and the row of its first ``first`` trials (at most
    ``trials``): what a run of ``first`` trials gives, since trials are counted in the order
    they end; its ``steps`` is None (the run went on past them)."""
    result = evaluate_policy(policy, resolve_scenario(scenario), agents, trials, 1, seed, max_steps)
    row = {"steps": result.steps, **result.summary.as_dict()}
    if first >= trials:
        return row, row
    return row, {"steps": None, **summarize(result.trials[:first]).as_dict()}


def _cell(value: float | None, digits: int = 3) -> str:
    return "–" if value is None or value != value else f"{value:.{digits}f}"


TABLE_HEADER = (
    "| N | method | success | EDP mean / std | collision | timeout | trials |",
    "|---:|---|---:|---:|---:|---:|---:|",
)


def paper_line(n: int, method: str, row: PaperRow) -> str:
    """The table row of the paper's ``method`` at N = ``n``."""
    edp = f"{row.edp_mean:.3f} / {_cell(row.edp_std)}"
    return f"| {n} | paper: {method} | {row.success:.3f} | {edp} | {row.collision:.3f} | | |"


def markdown(scenario: str, measured: dict[str, dict[int, dict]]) -> str:
    """One table under the scenario's name: per N, the paper's rows then ours."""
    return f"**{scenario}**\n\n{markdown_table(scenario, measured)}"


def markdown_table(scenario: str, measured: dict[str, dict[int, dict]]) -> str:
    """The table alone: per N, the paper's rows then ``measured``'s, in its order."""
    lines = list(TABLE_HEADER)
    counts = sorted({n for (name, n) in PAPER if name == scenario})
    for n in counts:
        for method, row in PAPER[(scenario, n)].items():
            lines.append(paper_line(n, method, row))
        for name, by_n in measured.items():
            r = by_n[n]
            edp = f"{_cell(r['edp_mean'])} / {_cell(r['edp_std'])}"
            rates = " | ".join(_cell(r[key]) for key in ("collision_rate", "timeout_rate"))
            lines.append(
                f"| {n} | **ours: {name}** | {_cell(r['success_rate'])} | {edp} | {rates} | {r['trials']} |"
            )
    return "\n".join(lines)
