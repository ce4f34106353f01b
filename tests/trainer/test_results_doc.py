"""docs/results.md's tables and README's headline table are generated from docs/tables-*.json."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from swarmnav_trainer import results_doc
from swarmnav_trainer.results_doc import (
    HEADLINE_BEGIN,
    HEADLINE_END,
    TABLE_FILES,
    TABLES_BEGIN,
    TABLES_END,
    regenerated,
)

ROOT = Path(__file__).resolve().parents[2]
REGENERATE = "run .venv/bin/python -m swarmnav_trainer.results_doc docs/results.md README.md"


@pytest.mark.parametrize("name", ["docs/results.md", "README.md"])
def test_the_generated_tables_are_current(name):
    text = (ROOT / name).read_text(encoding="utf-8")
    assert regenerated(text) == text, f"{name}'s generated tables are stale: {REGENERATE}"


def test_every_row_of_the_listed_files_is_in_the_tables_with_navigate_last():
    text = (ROOT / "docs/results.md").read_text(encoding="utf-8")
    block = text[text.index(TABLES_BEGIN) : text.index(TABLES_END)]
    for name in TABLE_FILES:
        for scenario, rows in json.loads((ROOT / "docs" / name).read_text(encoding="utf-8")).items():
            for key in rows:
                assert f"| **ours: {results_doc.row_label(key)}** |" in block, (name, scenario, key)
    basic = block[block.index("### basic") : block.index("### cross_road")]
    last_of_n40 = [line for line in basic.splitlines() if line.startswith("| 40 |")][-1]
    assert "ours: navigate" in last_of_n40 and "ours: pure RL" in basic


def test_a_changed_json_file_changes_the_block_and_only_it(tmp_path):
    docs = tmp_path / "docs"
    shutil.copytree(ROOT / "docs", docs, ignore=shutil.ignore_patterns("figures"))
    path = docs / "tables-hybrid-navigate.json"
    document = json.loads(path.read_text(encoding="utf-8"))
    document["basic"]["hybrid"]["40"]["success_rate"] = 0.5
    path.write_text(json.dumps(document), encoding="utf-8")
    text = f"intro\n{TABLES_BEGIN}\nold\n{TABLES_END}\nafter\n{HEADLINE_BEGIN}\nold\n{HEADLINE_END}\nend\n"
    updated = regenerated(text, docs)
    assert updated.startswith(f"intro\n{TABLES_BEGIN}\n\n### basic\n")
    assert updated.endswith(f"{HEADLINE_END}\nend\n")
    assert "| 40 | **ours: hybrid** | 0.500 |" in updated  # docs/results.md's row
    assert "| basic | 40 | 0.984 · 0.015 · 0.516 | 0.500 · " in updated  # README's
    assert "old" not in updated and regenerated(updated, docs) == updated


def test_the_command_rewrites_files_and_a_bad_one_changes_nothing(tmp_path, capsys):
    good, bad = tmp_path / "good.md", tmp_path / "bad.md"
    good.write_text(f"{TABLES_BEGIN}\nold\n{TABLES_END}\n", encoding="utf-8")
    bad.write_text("no markers\n", encoding="utf-8")
    assert results_doc.main([str(good), str(bad)]) == 2
    assert "expected <!-- results-tables:begin -->" in capsys.readouterr().err
    assert good.read_text(encoding="utf-8") == f"{TABLES_BEGIN}\nold\n{TABLES_END}\n"  # not written
    assert results_doc.main([str(good)]) == 0 and "### circle_transport" in good.read_text(encoding="utf-8")
    (tmp_path / "docs").mkdir()
    assert results_doc.main([str(good), "--docs", str(tmp_path / "docs")]) == 2
    assert "tables-hybrid-navigate.json: not a swarmnav-tables --json file" in capsys.readouterr().err
