"""A seed set: one config trained with several run seeds, measured checkpoint by checkpoint
and reported as mean ± std over the seeds, each seed's row beside it.

``swarmnav-tables --seed-set`` measures the set and writes the JSON below; docs/results.md
renders every ``docs/seeds-*.json`` through :func:`set_markdown`. The std is the sample
standard deviation over the run seeds (ddof = 1). A set may name one checkpoint the
committed one, measured with more trials (``committed_trials``): its seed row and the
mean use the first ``trials`` of those trials, which are the trials a ``trials``-trial
run ends with (the protocol counts trials in the order they end), so every seed of the
mean is measured alike.

The JSON file::

    {"seed_set": ROW LABEL, "std": "sample standard deviation over the run seeds (ddof = 1)",
     "checkpoints": [{"path": P, "run_seed": S}, ...], "committed": INDEX or null,
     "protocol": {"trials": T, "committed_trials": C, "seed": ..., "max_steps": ..., ...},
     "tables": {SCENARIO: {N: {"mean": FIGURES, "std": FIGURES, "seeds": [FIGURES, ...],
                               "committed": FIGURES (with a committed checkpoint)}}}}
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .paper import PAPER, TABLE_HEADER, PaperRow, paper_line

#: The figures averaged over seeds (``trials`` and ``steps`` are per seed only).
FIGURES = ("success_rate", "collision_rate", "timeout_rate", "edp_mean", "edp_std", "static_collision_rate")
STD_NOTE = "sample standard deviation over the run seeds (ddof = 1)"
MIN_SEEDS = 3  # the project's rule: a learned figure is the mean ± std over at least three run seeds
TARGET = "4 FC"
#: Config keys that may differ between the seeds of a set: the seed itself and bookkeeping
#: that changes no learned figure.
FREE_KEYS = (
    "run.seed",
    "run.torch_threads",
    "run.checkpoint_every",
    "env.timeout_s",
    "env.reconnect_timeout_s",
)
MEETS, MISSES = "✓", "✗"


def _value(figures: Mapping[str, Any], key: str) -> float:
    value = figures.get(key)
    return float("nan") if value is None else float(value)


def aggregate(seeds: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """``{"mean": ..., "std": ...}`` of each of `FIGURES` over ``seeds`` (std with ddof = 1;
    a figure some seed lacks, an EDP where nothing arrived, is NaN in both)."""
    values = np.array([[_value(figures, key) for key in FIGURES] for figures in seeds], dtype=float)
    mean, std = values.mean(axis=0), values.std(axis=0, ddof=1)
    return {
        "mean": dict(zip(FIGURES, mean.tolist(), strict=True)),
        "std": dict(zip(FIGURES, std.tolist(), strict=True)),
    }


def _flat(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in config.items():
        if isinstance(value, Mapping) and not prefix:  # sections; env.world stays one value
            flat.update(_flat(value, f"{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def check_seed_set(configs: Mapping[str, Mapping[str, Any]], flag: str = "--seed-set") -> None:
    """Refuse ``configs`` (path → its checkpoint's config dict) unless they are at least
    `MIN_SEEDS` runs of one config, apart from `FREE_KEYS`, with distinct run seeds.

    Raises:
        ValueError: naming ``flag``, the file and the first key that differs.
    """
    if len(configs) < MIN_SEEDS:
        raise ValueError(
            f"{flag}: needs at least {MIN_SEEDS} checkpoints (one a run seed), got {len(configs)}: "
            "a learned figure is the mean ± std over at least three run seeds"
        )
    (first_path, first), *others = ((path, _flat(config)) for path, config in configs.items())
    seen = {first.get("run.seed"): first_path}
    for path, flat in others:
        for key in sorted(set(first) | set(flat)):
            if key not in FREE_KEYS and first.get(key) != flat.get(key):
                raise ValueError(
                    f"{flag}: {path} was trained with {key} = {flat.get(key)!r}, {first_path} with "
                    f"{first.get(key)!r}: a seed set is one config trained with different run seeds"
                )
        seed = flat.get("run.seed")
        if seed in seen:
            raise ValueError(f"{flag}: {path} and {seen[seed]} both have run.seed {seed}: one a seed")
        seen[seed] = path


def _paper_figures(row: PaperRow) -> dict[str, float]:
    return {"success_rate": row.success, "edp_mean": row.edp_mean, "collision_rate": row.collision}


def cell(figures: Mapping[str, Any], key: str, row: PaperRow | None = None) -> str:
    """Whether ``figures`` meet the paper's ``row`` on ``key``: success ≥ paper, collision and
    EDP mean ≤ paper (`MEETS` / `MISSES`); "" where the paper has no such figure or ours is NaN."""
    paper = _paper_figures(row).get(key) if row else None
    value = _value(figures, key)
    if paper is None or math.isnan(value):
        return ""
    met = value >= paper if key == "success_rate" else value <= paper
    return MEETS if met else MISSES


def target_marks(figures: Mapping[str, Any], row: PaperRow) -> list[bool]:
    """Per success / collision / EDP mean: whether ``figures`` meet ``row`` (NaN misses)."""
    return [cell(figures, key, row) == MEETS for key in _paper_figures(row)]


def _number(value: float, digits: int = 3) -> str:
    return "–" if math.isnan(value) else f"{value:.{digits}f}"


def _marked(text: str, mark: str) -> str:
    return f"{text} {mark}" if mark else text


def _shown(figures: Mapping[str, Any], key: str, row: PaperRow | None) -> str:
    """``figures[key]``, marked against ``row`` where it has that figure."""
    return _marked(_number(_value(figures, key)), cell(figures, key, row))


def _figures_row(n: int, label: str, figures: Mapping[str, Any], row: PaperRow | None) -> str:
    """One row of one checkpoint's figures; marked against ``row`` when given."""
    success, collision, timeout, edp, edp_std = (
        _shown(figures, key, row)
        for key in ("success_rate", "collision_rate", "timeout_rate", "edp_mean", "edp_std")
    )
    cells = (success, f"{edp} / {edp_std}", collision, timeout, str(figures["trials"]))
    return f"| {n} | {label} | {' | '.join(cells)} |"


def _mean_row(n: int, label: str, by_n: Mapping[str, Any], row: PaperRow | None) -> str:
    mean, std = by_n["mean"], by_n["std"]

    def pm(key: str) -> str:
        text = f"{_number(_value(mean, key))} ± {_number(_value(std, key))}"
        return _marked(text, cell(mean, key, row))

    trials = [figures["trials"] for figures in by_n["seeds"]]
    count = f"{len(trials)} × {trials[0]}" if len(set(trials)) == 1 else ", ".join(map(str, trials))
    edp = f"{pm('edp_mean')} / {_number(_value(mean, 'edp_std'))}"
    cells = (pm("success_rate"), edp, pm("collision_rate"), pm("timeout_rate"), count)
    return f"| {n} | {label} | {' | '.join(cells)} |"


def set_table(document: Mapping[str, Any], scenario: str) -> str:
    """``scenario``'s table of a seed set: per N, the paper's 4 FC row, the mean ± std over the
    seeds, the committed checkpoint's row (if any) and each seed's row."""
    label, seeds = document["seed_set"], document["checkpoints"]
    committed = document.get("committed")
    lines = list(TABLE_HEADER)
    for n_text, by_n in sorted(document["tables"][scenario].items(), key=lambda item: int(item[0])):
        n = int(n_text)
        row = PAPER.get((scenario, n), {}).get(TARGET)
        if row is not None:
            lines.append(paper_line(n, TARGET, row))
        lines.append(_mean_row(n, f"**ours: {label}, mean ± std over {len(seeds)} run seeds**", by_n, row))
        if committed is not None:
            figures = by_n["committed"]
            name = f"ours: committed, run seed {seeds[committed]['run_seed']}"
            lines.append(_figures_row(n, name, figures, row))
        for seed, figures in zip(seeds, by_n["seeds"], strict=True):
            name = f"run seed {seed['run_seed']} ({seed['path']})"
            lines.append(_figures_row(n, name, figures, None))
    return "\n".join(lines)


def target_summary(document: Mapping[str, Any]) -> str:
    """How many of the paper's 4 FC figures the mean, and the committed checkpoint, meet."""
    parts = {"the mean": "mean"}
    if document.get("committed") is not None:
        parts["the committed checkpoint"] = "committed"
    counts = []
    for name, key in parts.items():
        marks = [
            met
            for scenario, by_n in document["tables"].items()
            for n, figures in by_n.items()
            if (row := PAPER.get((scenario, int(n)), {}).get(TARGET)) is not None
            for met in target_marks(figures[key], row)
        ]
        counts.append(f"{name} meets {sum(marks)} of {len(marks)}")
    return f"Against the paper's {TARGET} ({MEETS} meets or beats, {MISSES} misses): {'; '.join(counts)}."


def set_markdown(document: Mapping[str, Any]) -> str:
    """A seed set's tables, one per scenario, after a line saying what was measured."""
    protocol, seeds = document["protocol"], document["checkpoints"]
    committed = document.get("committed")
    about = f"{len(seeds)} run seeds, {protocol['trials']} trials a row each; ± is the {document['std']}"
    if committed is not None:
        about += (
            f"; the committed checkpoint (run seed {seeds[committed]['run_seed']}) was measured with "
            f"{protocol['committed_trials']} trials; its seed row and the mean use its first "
            f"{protocol['trials']}"
        )
    tables = "\n\n".join(f"**{s}**\n\n{set_table(document, s)}" for s in document["tables"])
    return f"{about}. {target_summary(document)}\n\n{tables}"


def read_set(path: Path) -> dict[str, Any]:
    """A ``swarmnav-tables --seed-set --json`` file.

    Raises:
        ValueError: the file is missing or is not such a file (named in the message).
    """
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
        for key in ("seed_set", "std", "checkpoints", "protocol", "tables"):
            if key not in document:
                raise ValueError(f"no {key!r}")
        set_markdown(document)  # every table renders
        return document
    except (OSError, ValueError, AttributeError, KeyError, TypeError, IndexError) as error:
        raise ValueError(f"{path}: not a swarmnav-tables --seed-set --json file ({error})") from None
