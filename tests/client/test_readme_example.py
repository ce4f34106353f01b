"""The "Script your own client" example of clients/python/README.md, run as written."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "clients" / "python" / "README.md"
HEADING = "### Example: Python with the generated stubs only"


def example_code() -> str:
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Script your own client") :]
    example = section[section.index(HEADING) :]
    match = re.search(r"```python\n(.*?)```", example, re.DOTALL)
    assert match, f"no python block under {HEADING!r}"
    return match.group(1)


def test_example_uses_only_the_generated_stubs():
    imports = [line for line in example_code().splitlines() if "swarmnav" in line and "import" in line]
    assert imports and all(line.startswith("from swarmnav.v1 import") for line in imports), imports


def test_example_runs_against_a_real_server(server_address: str, tmp_path: Path):
    script = tmp_path / "example.py"
    script.write_text(example_code(), encoding="utf-8")
    result = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120,
        env={**os.environ, "SWARMNAV_TARGET": server_address},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "protocol 2" in out and "basic" in out
    assert re.search(r"trials ended: \{.*'OUTCOME_ARRIVED': [1-9]", out), out
    assert re.search(r"^NOT_FOUND .+", out, re.MULTILINE), out
