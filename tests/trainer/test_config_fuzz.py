"""Fuzzing the trainer's config loader with mutations of every shipped config.

Sections and keys dropped, duplicated, renamed; values replaced by other types or
hostile numbers; the YAML text truncated or hit with random bytes. Each mutant is
refused with a `ConfigError` that starts with the field (``ppo.clip: ...``) or the
file, or accepted as a config whose every number is finite.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest
from fuzzing import fuzz, mangled, mutated
from hypothesis import given
from hypothesis import strategies as st
from swarmnav_trainer.config import ConfigError, TrainConfig, load_config, read_config_file

REPO = Path(__file__).resolve().parents[2]
FILES = sorted((REPO / "configs").glob("*.yaml"))
SECTIONS = TrainConfig().to_dict()  # section -> {key: default}
KEYS = sorted(set(SECTIONS) | {key for keys in SECTIONS.values() for key in keys})
DOTTED = [f"{section}.{key}" for section, keys in SECTIONS.items() for key in keys]
NUMBERS = st.one_of(
    st.sampled_from(
        [math.nan, math.inf, -math.inf, -1, 0, 1e300, -1e300, 5e-324, 10**30, "1e-4", ".inf", "nan"]
    ),
    st.integers(-(10**6), 10**6),
    st.floats(),
)
LEAVES = st.one_of(NUMBERS, st.none(), st.booleans(), st.text(max_size=12), st.sampled_from(KEYS))
VALUES = st.recursive(
    LEAVES,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.one_of(st.sampled_from(KEYS), LEAVES), inner, max_size=3),
    ),
    max_leaves=8,
)
NEW_KEYS = st.one_of(st.sampled_from(KEYS), LEAVES)
# "ppo.clip: ...", "env: ...", "--config: ...", "run.seed and run.torch_threads: ...", "ppo.'a b': ..."
FIELD = (
    r"""(--config|config|[a-z_]+(\.([^\s:'"]+|'(?:[^'\\]|\\.)*'|"(?:[^"\\]|\\.)*"))?( and [a-z_]+\.\w+)*)"""
)


def check_accepted(config: TrainConfig) -> None:
    for section in config.to_dict().values():
        for key, value in section.items():
            if isinstance(value, float):
                assert math.isfinite(value), (key, value)


def check(build, source: str) -> None:
    try:
        config = build()
    except ConfigError as error:
        assert re.match(rf"({FIELD}|{re.escape(source)}): \S", str(error)), str(error)
    else:
        check_accepted(config)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_mutated_config_data_is_refused_by_field_or_accepted(path):
    original = read_config_file(path)  # its base: merged in

    @fuzz(100)
    @given(data=mutated(original, VALUES, NUMBERS, NEW_KEYS))
    def run(data: Any) -> None:
        check(lambda: TrainConfig.from_dict(data, "fuzz"), "fuzz")

    run()


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_mangled_config_files_are_refused_by_field_or_accepted(path, tmp_path):
    target = tmp_path / path.name
    for config in FILES:  # the bases a mangled file may still name
        (tmp_path / config.name).write_bytes(config.read_bytes())

    @fuzz(60)
    @given(data=mangled(path.read_text()))
    def run(data: bytes) -> None:
        target.write_bytes(data)
        check(lambda: load_config(target), str(target))

    run()


def test_random_overrides_are_refused_by_field_or_accepted():
    keys = st.one_of(st.sampled_from(DOTTED), st.text(max_size=12))

    @fuzz(150)
    @given(overrides=st.dictionaries(keys, VALUES, max_size=3))
    def run(overrides: dict) -> None:
        check(lambda: load_config(FILES[0], overrides), str(FILES[0]))

    run()


@pytest.mark.parametrize(
    ("data", "field"),
    [
        (b"[" * 100_000, "--config"),
        (b"- " * 50_000 + b"x", "--config"),
        (b"\xff\xfe", "--config"),
        (b"ppo: {epochs: " + b"1" * 5000 + b"}", "--config"),  # PyYAML: ValueError
        (b"ppo: {anneal_lr: !!bool maybe}", "--config"),  # PyYAML: KeyError
        (b"ppo: {epochs: 0x" + b"f" * 5000 + b"}", "ppo.epochs"),
        (b"ppo: {clip: 0x" + b"f" * 5000 + b"}", "ppo.clip"),
        (b"ppo: {clip: .inf}", "ppo.clip"),
        (b"run: {max_minutes: .nan}", "run.max_minutes"),
        (b"ppo: &a [*a]", "ppo"),
        (b"ppo: {[1, 2]: 3}", "--config"),
        (b"ppo: {1: 2}", "ppo.1"),
        (b"1: {}\nx: {}", "hostile.yaml"),
    ],
)  # fmt: skip
def test_hostile_files_are_refused_by_field(data, field, tmp_path):
    path = tmp_path / "hostile.yaml"
    path.write_bytes(data)
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    assert re.match(rf"\S*{re.escape(field)}: ", str(caught.value)), str(caught.value)
    assert len(str(caught.value)) < 1000
