"""`swarmnav-tables --seed-set`: a config's run seeds as mean ± std (ddof = 1) with each seed's
row, and docs/results.md rendering docs/seeds-*.json after its tables."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from swarmnav_trainer import results_doc, seed_sets
from swarmnav_trainer.cli import tables
from swarmnav_trainer.paper import PAPER
from swarmnav_trainer.results_doc import TABLES_BEGIN, TABLES_END, regenerated

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "checkpoints" / "basic-hybrid-4fc.pt"
PROTOCOL = ["--scenario", "four_wall", "--trials", "10", "--max-steps", "3000"]


def variant(path: Path, run_seed: int, noise: float = 0.02, **config: dict) -> Path:
    """The committed checkpoint as if trained with ``run_seed``: weights nudged by seeded noise
    (so that the seeds' figures differ), ``config``'s sections updated."""
    payload = torch.load(COMMITTED, map_location="cpu", weights_only=False)
    payload["config"]["run"]["seed"] = run_seed
    for section, values in config.items():
        payload["config"][section].update(values)
    generator = torch.Generator().manual_seed(run_seed)
    payload["model"] = {
        key: value + noise * torch.randn(value.shape, generator=generator)
        if value.is_floating_point()
        else value
        for key, value in payload["model"].items()
    }
    torch.save(payload, path)
    return path


@pytest.fixture(scope="module")
def seed_set(tmp_path_factory):
    """Three run seeds of one config measured on four_wall, seed 0 the committed one (20 trials)."""
    folder = tmp_path_factory.mktemp("seeds")
    paths = [str(variant(folder / f"s{seed}.pt", seed, noise=0.02 * bool(seed))) for seed in range(3)]
    out = folder / "seeds.json"
    args = ["--seed-set", f"hybrid={paths[0]}", *paths[1:], "--committed", paths[0],
            "--committed-trials", "20", *PROTOCOL, "--json", str(out)]  # fmt: skip
    printed = io.StringIO()  # capsys is function-scoped: a module fixture captures by hand
    with contextlib.redirect_stdout(printed):
        assert tables.main(args) == 0
    return paths, json.loads(out.read_text(encoding="utf-8")), printed.getvalue()


def test_the_json_holds_each_seed_and_the_mean_and_sample_std(seed_set):
    paths, document, _ = seed_set
    assert document["seed_set"] == "hybrid" and document["std"] == seed_sets.STD_NOTE
    assert document["checkpoints"] == [{"path": path, "run_seed": seed} for seed, path in enumerate(paths)]
    assert document["committed"] == 0
    assert (
        document["protocol"] | {"trials": 10, "committed_trials": 20, "seed": 0, "max_steps": 3000}
        == (document["protocol"])
    )
    (cell,) = document["tables"]["four_wall"].values()
    assert list(document["tables"]["four_wall"]) == ["30"]
    assert [figures["trials"] for figures in cell["seeds"]] == [10, 10, 10]
    assert cell["committed"]["trials"] == 20 and cell["seeds"][0]["steps"] is None  # its first 10
    for key in seed_sets.FIGURES:
        values = np.array([np.nan if f[key] is None else f[key] for f in cell["seeds"]], dtype=float)
        for name, expected in (("mean", values.mean()), ("std", values.std(ddof=1))):
            got = np.nan if cell[name][key] is None else cell[name][key]
            np.testing.assert_allclose(got, expected, err_msg=f"{name} {key}")
    assert len({f["success_rate"] for f in cell["seeds"]} | {f["collision_rate"] for f in cell["seeds"]}) > 1


def test_the_committed_seed_row_is_what_a_run_of_trials_trials_gives(seed_set, tmp_path, capsys):
    paths, document, _ = seed_set
    out = tmp_path / "one.json"
    assert tables.main(["--checkpoint", f"hybrid={paths[0]}", *PROTOCOL, "--json", str(out)]) == 0
    alone = json.loads(out.read_text(encoding="utf-8"))["four_wall"]["hybrid"]["30"]
    first = document["tables"]["four_wall"]["30"]["seeds"][0]
    assert {**alone, "steps": None} == first


def test_the_markdown_shows_mean_std_the_marks_and_every_seed(seed_set):
    paths, document, printed = seed_set
    cell = document["tables"]["four_wall"]["30"]
    mean, std = cell["mean"], cell["std"]
    paper = PAPER[("four_wall", 30)]["4 FC"]
    success = f"{mean['success_rate']:.3f} ± {std['success_rate']:.3f}"
    mark = "✓" if mean["success_rate"] >= paper.success else "✗"
    assert f"| 30 | **ours: hybrid, mean ± std over 3 run seeds** | {success} {mark} |" in printed
    assert "| 30 | paper: 4 FC | 0.969 | 1.177 / – | 0.030 | | |" in printed
    assert f"| 30 | ours: committed, run seed 0 | {cell['committed']['success_rate']:.3f} " in printed
    for seed, path in enumerate(paths):
        assert f"| 30 | run seed {seed} ({path}) | {cell['seeds'][seed]['success_rate']:.3f} |" in printed
    assert "| 3 × 10 |" in printed
    assert "Against the paper's 4 FC (✓ meets or beats, ✗ misses): the mean meets " in printed
    assert printed.index("**four_wall**") < printed.index("Against the paper's")


def test_results_doc_renders_a_seed_set_after_the_unchanged_tables(seed_set, tmp_path):
    _, document, printed = seed_set
    docs = tmp_path / "docs"
    shutil.copytree(ROOT / "docs", docs, ignore=shutil.ignore_patterns("figures"))
    committed = (ROOT / "docs/results.md").read_text(encoding="utf-8")
    before = committed[: committed.index(TABLES_END)].rstrip()  # ends with circle_transport's table
    (docs / "seeds-hybrid.json").write_text(json.dumps(document), encoding="utf-8")
    updated = regenerated(committed, docs)
    assert TABLES_BEGIN in before and updated.startswith(before)  # the tables as before
    block = updated[len(before) : updated.index(TABLES_END)]
    assert block.startswith(
        "\n\n### Run seeds: hybrid (`seeds-hybrid.json`)\n\n3 run seeds, 10 trials a row each"
    )
    assert "**four_wall**" in block and "mean ± std over 3 run seeds" in block
    for line in printed.splitlines():
        if line.startswith("| 30 |"):
            assert line in block
    assert regenerated(updated, docs) == updated
    (docs / "seeds-bad.json").write_text(json.dumps({"seed_set": "x"}), encoding="utf-8")
    with pytest.raises(ValueError, match="seeds-bad.json: not a swarmnav-tables --seed-set --json file"):
        results_doc.tables_markdown(docs)


def test_aggregate_is_numpys_mean_and_ddof_1_std_and_a_missing_figure_is_nan():
    seeds = [dict.fromkeys(seed_sets.FIGURES, value) for value in (0.2, 0.5, 0.9)]
    seeds[1]["edp_mean"] = None  # nothing arrived
    result = seed_sets.aggregate(seeds)
    assert result["mean"]["success_rate"] == pytest.approx(np.mean([0.2, 0.5, 0.9]))
    assert result["std"]["success_rate"] == pytest.approx(np.std([0.2, 0.5, 0.9], ddof=1))
    assert np.isnan(result["mean"]["edp_mean"]) and np.isnan(result["std"]["edp_mean"])


def test_the_marks_count_an_equal_figure_as_met():
    paper = PAPER[("basic", 40)]["4 FC"]
    equal = {"success_rate": paper.success, "collision_rate": paper.collision, "edp_mean": paper.edp_mean}
    assert seed_sets.target_marks(equal, paper) == [True, True, True]
    worse = {"success_rate": paper.success - 0.001, "collision_rate": 1.0, "edp_mean": None}
    assert seed_sets.target_marks(worse, paper) == [False, False, False]
    assert seed_sets.cell(equal, "timeout_rate", paper) == ""  # the paper prints no timeout rate


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    folder = tmp_path_factory.mktemp("refused")
    paths = {seed: str(variant(folder / f"s{seed}.pt", seed, noise=0.0)) for seed in range(3)}
    paths["other"] = str(variant(folder / "other.pt", 3, noise=0.0, ppo={"entropy_coef": 0.01}))
    shutil.copy(paths[0], folder / "copy.pt")
    paths["copy"] = str(folder / "copy.pt")
    return paths


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (lambda p: ["--seed-set", f"h={p[0]}"], "--seed-set: needs at least 3 checkpoints"),
        (lambda p: ["--seed-set", f"h={p[0]}", p[1]], "--seed-set: needs at least 3 checkpoints"),
        (lambda p: ["--seed-set", p[0], p[1], p[2]], "--seed-set: expected NAME=PATH PATH"),
        (
            lambda p: ["--seed-set", f"h={p[0]}", p[1], p["other"]],
            "was trained with ppo.entropy_coef = 0.01",
        ),
        (lambda p: ["--seed-set", f"h={p[0]}", p[1], p["copy"]], "both have run.seed 0"),
        (lambda p: ["--seed-set", f"h={p[0]}", p[1], p[0]], "--seed-set: {} is given twice"),
        (lambda p: ["--seed-set", f"h={p[0]}", p[1], "missing.pt"], "--seed-set: no such file: missing.pt"),
        (lambda p: ["--seed-set", f"h={p[0]}", p[1], p[2], "--navigate"], "--seed-set: measured alone"),
        (lambda p: ["--seed-set", f"h={p[0]}", p[1], p[2], "--committed", p["other"]], "--committed: "),
        (
            lambda p: ["--seed-set", f"h={p[0]}", p[1], p[2], "--committed-trials", "20"],
            "--committed-trials: only with --committed",
        ),  # fmt: skip
        (
            lambda p: ["--seed-set", f"h={p[0]}", p[1], p[2], "--committed", p[0], "--committed-trials", "5"],
            "--committed-trials: must be >= --trials (10), got 5",
        ),  # fmt: skip
        (lambda p: ["--navigate", "--committed", p[0]], "--committed: only with --seed-set"),
    ],
)
def test_a_bad_seed_set_is_refused_naming_the_flag_and_writes_nothing(
    checkpoints, args, message, tmp_path, capsys
):
    out = tmp_path / "seeds.json"
    argv = [*args(checkpoints), *PROTOCOL, "--json", str(out)]
    assert tables.main(argv) == 2
    assert message.format(checkpoints[0]) in capsys.readouterr().err
    assert not out.exists()
