"""docs/results.md's tables and README.md's headline table, generated from docs/tables-*.json
(the files ``swarmnav-tables --json`` wrote) and docs/seeds-*.json (``swarmnav-tables
--seed-set --json``: a config's run seeds, rendered after the tables as mean ± std and each
seed's row).

``python -m swarmnav_trainer.results_doc docs/results.md README.md`` rewrites the block
between each file's markers (`TABLES_BEGIN` / `TABLES_END`, `HEADLINE_BEGIN` /
`HEADLINE_END`) from the JSON files beside docs/results.md; a test fails while either is
stale. The prose around the blocks is written by hand.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .markdown_blocks import replace_block
from .paper import PAPER, markdown_table
from .seed_sets import read_set, set_markdown

TABLES_BEGIN = "<!-- results-tables:begin -->"
TABLES_END = "<!-- results-tables:end -->"
HEADLINE_BEGIN = "<!-- results-headline:begin -->"
HEADLINE_END = "<!-- results-headline:end -->"
DOCS = Path(__file__).resolve().parents[2] / "docs"

#: The JSON files of docs/results.md's tables, in the order of their rows (navigate, the
#: floor, comes last); docs/tables-28-minute-*.json belongs to docs/experiments.md.
TABLE_FILES = (
    "tables-hybrid-navigate.json",
    "tables-hybrid-blocked-moves-masked.json",
    "tables-hybrid-circle-temperature-0.1.json",
    "tables-hybrid-blocked-and-contact-moves-masked.json",
    "tables-hybrid-circle-blocked-and-contact-moves-masked-temperature-0.1.json",
    "tables-hybrid-blocked-and-contact-moves-masked-temperature-0.3.json",
    "tables-hybrid-blocked-and-contact-moves-masked-temperature-0.5.json",
    "tables-masked-training-temperature-0.5.json",
    "tables-pure-rl.json",
    "tables-pure-rl-blocked-moves-masked.json",
    "tables-pure-rl-circle-temperature-0.1.json",
    "tables-velocity.json",
    "tables-orca.json",
    "tables-orca-pinned-off.json",
    "tables-orca-no-margin.json",
)
LAST_ROWS = ("navigate",)
#: The seed sets' JSON files, rendered after the tables in the order of their names.
SEED_SETS = "seeds-*.json"
#: README's columns: heading → (file, row) of the measured figures.
HEADLINE = {
    "hybrid": ("tables-hybrid-navigate.json", "hybrid"),
    "hybrid, both masks, T = 0.5": (
        "tables-hybrid-blocked-and-contact-moves-masked-temperature-0.5.json",
        "hybrid, blocked and contact moves masked, temperature 0.5",
    ),
    "masked training, both masks, T = 0.5": (
        "tables-masked-training-temperature-0.5.json",
        "masked-training, blocked and contact moves masked, temperature 0.5",
    ),
    "ORCA": ("tables-orca.json", "orca"),
}
HEADLINE_PAPER = "4 FC"

Rows = dict[str, dict[str, dict[int, dict]]]  # scenario → row label → N → figures


def row_label(key: str) -> str:
    """A row's label in the docs: its key in the JSON file, with pure_rl written as in the paper."""
    return key.replace("pure_rl", "pure RL", 1) if key.startswith("pure_rl") else key


def read_rows(docs: Path, name: str) -> Rows:
    """One ``swarmnav-tables --json`` file's rows, N as integers.

    Raises:
        ValueError: the file is missing or is not such a file (named in the message).
    """
    path = docs / name
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
        return {
            scenario: {key: {int(n): figures for n, figures in by_n.items()} for key, by_n in rows.items()}
            for scenario, rows in document.items()
        }
    except (OSError, ValueError, AttributeError) as error:
        raise ValueError(f"{path}: not a swarmnav-tables --json file ({error})") from None


def table_rows(docs: Path) -> Rows:
    """Every row of `TABLE_FILES`, per scenario, in file order with `LAST_ROWS` last."""
    rows: Rows = {}
    for name in TABLE_FILES:
        for scenario, by_key in read_rows(docs, name).items():
            for key, by_n in by_key.items():
                rows.setdefault(scenario, {})[row_label(key)] = by_n
    return {
        scenario: dict(sorted(by_label.items(), key=lambda item: item[0] in LAST_ROWS))
        for scenario, by_label in rows.items()
    }


def scenarios() -> list[str]:
    """The paper's scenarios, in the order of its tables."""
    return list(dict.fromkeys(scenario for scenario, _ in PAPER))


def tables_markdown(docs: Path = DOCS) -> str:
    """One table per scenario: the paper's rows, then every measured row; then each seed set's."""
    rows = table_rows(docs)
    tables = [f"### {s}\n\n{markdown_table(s, rows.get(s, {}))}" for s in scenarios()]
    for path in sorted(docs.glob(SEED_SETS)):
        document = read_set(path)
        tables.append(f"### Run seeds: {document['seed_set']} (`{path.name}`)\n\n{set_markdown(document)}")
    return "\n\n".join(tables)


def _cell(figures: dict) -> str:
    edp = figures.get("edp_mean", figures.get("edp"))
    edp_text = "–" if edp is None or edp != edp else f"{edp:.3f}"
    return f"{figures['success_rate']:.3f} · {figures['collision_rate']:.3f} · {edp_text}"


def headline_markdown(docs: Path = DOCS) -> str:
    """README's table: per table and N, success · collision · EDP of the paper's 4 FC and of
    `HEADLINE`'s rows."""
    columns = {heading: read_rows(docs, name) for heading, (name, _) in HEADLINE.items()}
    lines = [
        f"| table | N | paper: {HEADLINE_PAPER} | {' | '.join(HEADLINE)} |",
        "|---|---:|---|" + "---|" * len(HEADLINE),
    ]
    for scenario in scenarios():
        for n in sorted(n for s, n in PAPER if s == scenario):
            paper = PAPER[(scenario, n)][HEADLINE_PAPER]
            cells = [_cell({"success_rate": paper.success, "collision_rate": paper.collision,
                            "edp": paper.edp_mean})]  # fmt: skip
            for heading, (_, key) in HEADLINE.items():
                cells.append(_cell(columns[heading][scenario][key][n]))
            lines.append(f"| {scenario} | {n} | {' | '.join(cells)} |")
    return "\n".join(lines)


def regenerated(document: str, docs: Path = DOCS) -> str:
    """``document`` with whichever of the two blocks it holds regenerated.

    Raises:
        ValueError: it holds neither block, a block's markers are out of order, or a JSON file is bad.
    """
    blocks = (
        (TABLES_BEGIN, TABLES_END, tables_markdown, False),
        (HEADLINE_BEGIN, HEADLINE_END, headline_markdown, True),  # README: every line counts
    )
    found = False
    for begin, end, make, tight_end in blocks:
        if begin in document or end in document:
            document = replace_block(document, begin, end, make(docs), tight_end)
            found = True
    if not found:
        raise ValueError(f"expected {TABLES_BEGIN} or {HEADLINE_BEGIN} ... its end marker in the document")
    return document


def main(argv: list[str] | None = None) -> int:
    """``python -m swarmnav_trainer.results_doc FILE...``: rewrite each FILE's generated blocks."""
    parser = argparse.ArgumentParser(prog="python -m swarmnav_trainer.results_doc", description=__doc__)
    parser.add_argument("files", type=Path, nargs="+", help="Markdown files holding the markers")
    parser.add_argument("--docs", type=Path, default=DOCS, help="where the tables-*.json files are")
    args = parser.parse_args(argv)
    updated = {}
    for path in args.files:  # every file is generated before any is written: an error changes nothing
        try:
            updated[path] = regenerated(path.read_text(encoding="utf-8"), args.docs)
        except (OSError, ValueError) as error:
            print(f"{parser.prog}: {path}: {error}", file=sys.stderr)
            return 2
    for path, text in updated.items():
        path.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
