"""Reading the deployment files the way Docker and Compose do, for the deploy tests.

- `dockerfile_stages(path)`: each build stage's instructions, continuation lines joined.
- `interpolate(value, env)`: Compose's ``${VAR:-default}`` / ``${VAR-default}`` /
  ``${VAR}`` / ``$VAR`` / ``$$`` substitution, applied to strings, lists and mappings.
"""

from __future__ import annotations

import json
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
_VARIABLE = re.compile(r"\$\$|\$\{(?P<braced>[A-Za-z_][A-Za-z0-9_]*)(?:(?P<op>:?-)(?P<default>[^}]*))?\}"
                       r"|\$(?P<bare>[A-Za-z_][A-Za-z0-9_]*)")  # fmt: skip


@dataclass
class Stage:
    name: str
    base: str
    instructions: list[tuple[str, str]] = field(default_factory=list)

    def all(self, keyword: str) -> list[str]:
        return [args for kw, args in self.instructions if kw == keyword]

    def last(self, keyword: str) -> str:
        found = self.all(keyword)
        assert found, f"stage {self.name}: no {keyword}"
        return found[-1]


def dockerfile_stages(path: Path) -> dict[str, Stage]:
    """Stages by name (``FROM image AS name``), in file order."""
    logical: list[str] = []
    pending = ""
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.endswith("\\"):
            pending += line[:-1].strip() + " "
            continue
        logical.append(pending + line)
        pending = ""
    stages: dict[str, Stage] = {}
    current: Stage | None = None
    for line in logical:
        keyword, _, args = line.partition(" ")
        keyword, args = keyword.upper(), args.strip()
        if keyword == "FROM":
            words = args.split()
            current = Stage(words[2] if len(words) == 3 else str(len(stages)), words[0])
            stages[current.name] = current
        elif current is not None:
            current.instructions.append((keyword, args))
    return stages


def exec_form(args: str) -> list[str]:
    """A CMD / HEALTHCHECK CMD argument list: JSON exec form, else shell words."""
    args = args.strip()
    return json.loads(args) if args.startswith("[") else shlex.split(args)


def healthcheck_command(args: str) -> list[str]:
    """The command of ``HEALTHCHECK [--options] CMD ...``."""
    words = args.split(" CMD ", 1)
    assert len(words) == 2, f"HEALTHCHECK without CMD: {args}"
    return exec_form(words[1])


def interpolate(value: Any, env: dict[str, str]) -> Any:
    """Compose variable substitution over a parsed compose value."""
    if isinstance(value, str):
        return _VARIABLE.sub(lambda match: _substitute(match, env), value)
    if isinstance(value, list):
        return [interpolate(item, env) for item in value]
    if isinstance(value, dict):
        return {key: interpolate(item, env) for key, item in value.items()}
    return value


def _substitute(match: re.Match[str], env: dict[str, str]) -> str:
    if match.group(0) == "$$":
        return "$"
    name = match.group("braced") or match.group("bare")
    op, default = match.group("op"), match.group("default") or ""
    if op == ":-":
        return env.get(name) or default
    if op == "-":
        return env.get(name, default)
    return env.get(name, "")
