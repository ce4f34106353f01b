"""Golden files: each shipped config's resolved dictionary, the committed checkpoints'
configs, and the config reference in docs/training.md.

After a deliberate change to a config or a field, regenerate both with
``.venv/bin/python tests/trainer/test_resolved_configs.py`` and review the diff.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from swarmnav_trainer.checkpoint import read_checkpoint
from swarmnav_trainer.cli import train as train_cli
from swarmnav_trainer.config import TrainConfig, load_config
from swarmnav_trainer.config_reference import BEGIN, END, markdown_reference, with_reference

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
GOLDEN = Path(__file__).parent / "data" / "resolved_configs.json"
TRAINING_DOC = ROOT / "docs" / "training.md"
REGENERATE = "regenerate with `.venv/bin/python tests/trainer/test_resolved_configs.py`"
# Which config each committed checkpoint was trained with (README, Results).
CHECKPOINTS = {
    "basic-hybrid-4fc.pt": "basic.yaml",
    "basic-pure-rl-4fc.pt": "pure_rl.yaml",
    "basic-hybrid-masked-4fc.pt": "basic_masked.yaml",
    "general-orca-4fc.pt": "general_orca.yaml",
}


def resolved_configs() -> dict[str, dict]:
    """Every shipped config's resolved dictionary, as JSON would give it back."""
    return json.loads(json.dumps({path.name: load_config(path).to_dict() for path in CONFIGS}))


def test_each_shipped_config_resolves_to_its_pinned_dictionary():
    pinned = json.loads(GOLDEN.read_text(encoding="utf-8"))
    resolved = resolved_configs()
    assert sorted(resolved) == sorted(pinned), REGENERATE
    for name, values in resolved.items():
        assert values == pinned[name], f"{name} resolves differently from {GOLDEN.name}: {REGENERATE}"


@pytest.mark.parametrize(("checkpoint", "config"), CHECKPOINTS.items())
def test_each_committed_checkpoint_was_trained_with_its_config(checkpoint, config):
    stored = read_checkpoint(ROOT / "checkpoints" / checkpoint)["config"]
    # from_dict fills the keys added since (validation.temperature) with their defaults
    trained = json.loads(json.dumps(TrainConfig.from_dict(stored).to_dict()))
    shipped = json.loads(GOLDEN.read_text(encoding="utf-8"))[config]
    # a machine's knob, given on the command line of some runs: not the config's
    trained["run"].pop("torch_threads"), shipped["run"].pop("torch_threads")
    assert trained == shipped


def test_the_config_reference_in_docs_training_md_is_current():
    text = TRAINING_DOC.read_text(encoding="utf-8")
    assert with_reference(text) == text, f"docs/training.md's config reference is stale: {REGENERATE}"


def test_the_reference_names_every_key_and_the_flag_prints_it(capsys):
    reference = markdown_reference()
    for section, keys in TrainConfig().to_dict().items():
        assert f"### `{section}`" in reference
        for key in keys:
            assert f"| `{section}.{key}` |" in reference
    with pytest.raises(SystemExit) as exited:
        train_cli.parser().parse_args(["--config-reference"])
    assert exited.value.code == 0
    assert capsys.readouterr().out == reference


def test_the_reference_block_is_replaced_in_place_and_needs_both_markers():
    document = f"intro\n{BEGIN}\nold text\n{END}\nafter\n"
    updated = with_reference(document)
    assert updated.startswith(f"intro\n{BEGIN}\n") and updated.endswith(f"{END}\nafter\n")
    assert "old text" not in updated and with_reference(updated) == updated
    for broken in ("no markers", f"{END}\n{BEGIN}", BEGIN):
        with pytest.raises(ValueError, match="config-reference:begin"):
            with_reference(broken)


def regenerate() -> None:
    """Rewrite the pinned dictionaries and docs/training.md's reference block."""
    GOLDEN.write_text(json.dumps(resolved_configs(), indent=2) + "\n", encoding="utf-8")
    TRAINING_DOC.write_text(with_reference(TRAINING_DOC.read_text(encoding="utf-8")), encoding="utf-8")
    print(f"wrote {GOLDEN.relative_to(ROOT)} and {TRAINING_DOC.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    regenerate()
