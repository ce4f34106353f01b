"""The ```-fenced code blocks of README.md and docs/*.md, and the commands of a shell block."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]

BLOCK = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
KEY_CHARS = 60
COMMENT = re.compile(r"(?:^|\s+)#\s.*$")


@dataclass(frozen=True)
class Block:
    """One fenced block: its page (relative to the repository), line, fence language and body."""

    page: str
    line: int
    language: str
    text: str

    @property
    def key(self) -> tuple[str, str]:
        """(page, its first line's start): how the catalogue names the block, stable while
        lines move (the first line less its comment, spaces collapsed, at most KEY_CHARS)."""
        first = self.text.split("\n", 1)[0]
        return self.page, " ".join((strip_comment(first) or first).split())[:KEY_CHARS]

    def where(self) -> str:
        return f"{self.page}:{self.line} ({self.key[1]!r})"


def page_blocks(page: Path) -> list[Block]:
    text = page.read_text(encoding="utf-8")
    name = str(page.relative_to(REPO))
    return [
        Block(name, text.count("\n", 0, match.start()) + 1, match.group(1).strip(), match.group(2))
        for match in BLOCK.finditer(text)
    ]


def all_blocks() -> list[Block]:
    return [block for page in PAGES for block in page_blocks(page)]


def commands(text: str) -> list[str]:
    """A shell block's commands: `\\`-continued lines joined, blank and comment-only lines dropped."""
    result: list[str] = []
    pending = ""
    for line in text.splitlines():
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1].rstrip() + " "
            continue
        command = (pending + line).strip()
        pending = ""
        if command and not command.startswith("#"):
            result.append(command)
    return result


def strip_comment(command: str) -> str:
    """The command without its trailing `# comment` (none of the documented commands quotes a `#`)."""
    return COMMENT.sub("", command).rstrip()


def transcript(text: str) -> list[tuple[str, list[str]]]:
    """A console block's `$ command` lines, each with the output lines printed under it."""
    result: list[tuple[str, list[str]]] = []
    for line in text.splitlines():
        if line.startswith("$ "):
            result.append((line[2:].strip(), []))
        elif line.strip() and result:
            result[-1][1].append(line)
    return result
