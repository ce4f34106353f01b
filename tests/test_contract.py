"""The wire contract: buf lint clean, no breaking change since the pinned commit, stubs fresh."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_committed_stubs_match_the_proto():
    result = subprocess.run(
        [sys.executable, "scripts/generate_proto.py", "--check"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr


def _buf(*args: str) -> subprocess.CompletedProcess:
    buf = ROOT / "node_modules" / ".bin" / "buf"
    assert buf.exists(), "run `npm ci` (make test does) to install @bufbuild/buf"
    return subprocess.run([str(buf), *args], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_proto_passes_buf_lint():
    result = _buf("lint")
    assert result.returncode == 0, result.stdout + result.stderr


def test_proto_has_no_breaking_change_since_the_pinned_commit():
    """`make lint`'s check: swarmnav.v1 changes only additively after the committed baseline image."""
    found = re.search(r"^PROTO_BASELINE_IMAGE := (\S+)$", (ROOT / "Makefile").read_text(), re.M)
    assert found, "the Makefile names PROTO_BASELINE_IMAGE"
    assert (ROOT / found[1]).is_file(), found[1]
    result = _buf("breaking", "proto", "--against", found[1])
    assert result.returncode == 0, result.stdout + result.stderr
