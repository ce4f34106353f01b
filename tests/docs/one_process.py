"""Run console-script commands of this checkout one after another in one Python process:
``python one_process.py`` reads lines from stdin, each a JSON list of argv lists (each
starting with the script's name), and answers each with one line, the JSON object
``{"codes": [...], "outputs": [...]}``, until stdin ends (a page's commands, block after
block, in one process: `doc_sandbox.Sandbox`).

Each command runs the function its console script runs (``project.scripts``), with that
argv, as the script would: its exit code is what it returns or raises as `SystemExit` (an
uncaught exception: its traceback and 1); its output is its own (file descriptors 1 and 2,
so also what libraries and child processes print), its stdout then its stderr. What it
saves: the interpreter's start and the imports the commands share (torch, numba's cached
kernels), paid once instead of once a command.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import traceback
from importlib.metadata import entry_points
from pathlib import Path


def run_one(argv: list[str]) -> int:
    """Run one console script's function with ``argv``; its exit code."""
    (script,) = entry_points(group="console_scripts", name=Path(argv[0]).name)
    sys.argv = list(argv)
    try:
        code = script.load()(argv[1:])
    except SystemExit as stop:
        code = stop.code
    except BaseException:  # noqa: BLE001 - reported as the script would: its traceback, exit 1
        traceback.print_exc()
        code = 1
    if code is None or isinstance(code, int):
        return code or 0
    print(code, file=sys.stderr)  # SystemExit("message"): the message, exit 1
    return 1


def captured(argv: list[str]) -> tuple[int, str]:
    """`run_one` with file descriptors 1 and 2 on files of their own: its code, its stdout
    then its stderr (as ``subprocess.run``'s ``stdout + stderr``)."""
    sinks = [tempfile.TemporaryFile("w+b") for _ in range(2)]
    saved = [os.dup(1), os.dup(2)]
    sys.stdout.flush(), sys.stderr.flush()
    for fd, sink in zip((1, 2), sinks, strict=True):
        os.dup2(sink.fileno(), fd)
    try:
        code = run_one(argv)
    finally:
        sys.stdout.flush(), sys.stderr.flush()
        for fd, copy in zip((1, 2), saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)
    output = ""
    for sink in sinks:
        sink.seek(0)
        output += sink.read().decode("utf-8", errors="replace")
        sink.close()
    return code, output


def run_all(commands: list[list[str]]) -> dict[str, list]:
    """Each command's code and output, up to the first that fails."""
    codes, outputs = [], []
    for argv in commands:
        code, output = captured(argv)
        codes.append(code)
        outputs.append(output)
        if code != 0:
            break  # as `bash -e` stops at a failed command
    return {"codes": codes, "outputs": outputs}


def main() -> None:
    for line in iter(sys.stdin.readline, ""):
        if line.strip():
            print(json.dumps(run_all(json.loads(line))), flush=True)


if __name__ == "__main__":
    main()
