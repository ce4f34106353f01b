"""Where the docs' commands run: a sandbox that looks like the repository root, and the one
place a documented command is changed for the test.

The sandbox is a fresh folder with a symlink to each top-level entry of the repository
(`configs/`, `checkpoints/`, `.venv/`, `tests/`, ...), so the commands' relative paths
resolve as in a checkout, except the paths the commands write: `runs/`, `docs/` (the
tables and figures commands write `docs/tables-*.json` and `docs/figures/*.gif`; here a
fresh folder with an empty `figures/`), `certs/`, `token`, and `clients/node/node_modules`
(`npm ci` installs its own there). Commands run with `bash -euo pipefail`, `.venv/bin`
first on PATH, one thread per torch process (the test machine is small and shared), and
unbuffered Python output (the test reads the commands' progress as it comes).

`adapt` is the only change to a command's text (`SET_OPTIONS`, `SHRINK_OPTIONS`, and the
documented fixed port 50051 pointed at the server the test runs), `adapt_snippet` to a
snippet's (that port, and `STEP_LOOP`).
"""

from __future__ import annotations

import json
import os
import re
import select
import shlex
import signal
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

from doc_blocks import REPO, strip_comment

# Paths the documented commands write: fresh in the sandbox, never links into the checkout.
WRITTEN = {"runs", "docs", "certs", "token", ".git"}

DOCUMENTED_ADDRESS = re.compile(r"\b(?:127\.0\.0\.1|SIM|host-[ab]):50051\b")

# Training: the documented config and flags, with rollouts and a network small enough that
# the first update comes within seconds, and a run of one update (its validation a few steps
# of one trial a map): the run ends by itself, after its update line (`MUST_PRINT`), so
# consecutive runs can share one process (`Sandbox.shell_all`).
TINY_STEPS = 256
TINY_TRAINING = {
    "--ppo.buffer_size": str(TINY_STEPS),
    "--ppo.batch_size": "128",
    "--ppo.epochs": "1",
    "--model.hidden_units": "16",
    "--model.layers": "1",
    "--run.total_steps": str(TINY_STEPS),
    "--validation.trials": "1",
    "--validation.max_steps": "20",
}
# A resumed run goes on for one update more than the run it continues.
RESUMED_TRAINING = {**TINY_TRAINING, "--run.total_steps": str(2 * TINY_STEPS)}

# Options set on every documented command of a program (replaced, or added when missing).
SET_OPTIONS: dict[str, dict[str, str]] = {
    "swarmnav-server": {"--port": "0"},  # a free port for the fixed one
    "tensorboard": {"--port": "0"},
    "swarmnav-train": TINY_TRAINING,
    "swarmnav-eval": {"--trials": "1", "--max-steps": "50"},  # the protocol, a few steps of it
    "swarmnav-tables": {"--trials": "1", "--max-steps": "50", "--scenario": "basic"},  # one table
    "swarmnav-bench sim": {"--seconds": "0.2"},  # timings: the figures are not checked
    "swarmnav-bench grpc": {"--seconds": "0.2"},
    "swarmnav-bench load": {"--seconds": "0.5", "--baseline-seconds": "0.5", "--clients": "2"},
}
# Options shrunk where a documented command has them.
SHRINK_OPTIONS: dict[str, dict[str, str]] = {
    "swarmnav-server": {"--viewer-port": "0"},
    "swarmnav-eval": {"--render-steps": "8"},
}


# A snippet's step loop (`range(1000)`, `i < 1000`): a few steps show it works, as many as
# the documented count show nothing more.
STEP_LOOP = re.compile(r"\b(range\(|i < )1000\b")
SNIPPET_STEPS = "20"


def adapt_snippet(text: str, port: int) -> str:
    """A Python or Node snippet as the test runs it: the documented address pointed at
    ``port``, its step loops `SNIPPET_STEPS` long."""
    return STEP_LOOP.sub(rf"\g<1>{SNIPPET_STEPS}", DOCUMENTED_ADDRESS.sub(f"127.0.0.1:{port}", text))


def program(command: str) -> str:
    """The command's program (a path's last part), with its subcommand if it has one."""
    words = shlex.split(strip_comment(command))
    words = [w for w in words if not re.fullmatch(r"[A-Z_]+=.*", w)]  # VAR=value prefixes
    name = Path(words[0]).name if words else ""
    if len(words) > 1 and re.fullmatch(r"[a-z]+", words[1]) and name.startswith("swarmnav-"):
        return f"{name} {words[1]}"
    return name


def _options(command: str) -> tuple[dict[str, str], dict[str, str]]:
    """The options `SET_OPTIONS` and `SHRINK_OPTIONS` give the command's program and subcommand."""
    name = program(command)
    keys = (name.split(" ")[0], name)
    set_options = {k: v for key in keys for k, v in SET_OPTIONS.get(key, {}).items()}
    shrink_options = {k: v for key in keys for k, v in SHRINK_OPTIONS.get(key, {}).items()}
    return set_options, shrink_options


def adapt(command: str, port: int) -> str:
    """The documented command as the test runs it: sizes and ports from the tables above,
    the documented address 50051 (also as `SIM:` or `host-a:`) pointed at ``port``."""
    command = DOCUMENTED_ADDRESS.sub(f"127.0.0.1:{port}", command)
    set_options, shrink_options = _options(command)
    if program(command) == "swarmnav-train" and re.search(r"\s--resume\b", command):
        set_options = {**set_options, **RESUMED_TRAINING}
    if program(command) == "swarmnav-eval" and re.search(r"\s--render\b", command):
        # a rendered episode takes none of the test protocol's flags (the command refuses them)
        set_options = {k: v for k, v in set_options.items() if k not in ("--trials", "--max-steps")}
    if not set_options and not shrink_options:
        return command
    command = strip_comment(command)
    for option, value in {**shrink_options, **set_options}.items():
        pattern = re.compile(rf"(?<=\s){re.escape(option)}(?:\s+|=)\S+")
        if pattern.search(command):
            command = pattern.sub(f"{option} {value}", command)
        elif option in set_options:
            command += f" {option} {value}"
    return command


@dataclass
class LongRunning:
    """A program that runs until stopped: ready once its output matches ``ready`` (group 1,
    where there is one, is the address it serves); stopped with SIGINT, it exits with one
    of ``exit_codes``."""

    ready: str
    exit_codes: tuple[int, ...] = (0,)


LONG_RUNNING = {
    "swarmnav-server": LongRunning(r"swarmnav-server listening on (\S+)"),
    "tensorboard": LongRunning(r"TensorBoard \S+ at (http://\S+)"),
}
#: What a documented command that runs to its end must print, by program: a training run,
#: its update line (the progress bar's statistics).
MUST_PRINT = {"swarmnav-train": r"succ="}
#: A plain call of one of this checkout's console scripts: no shell syntax but quoting, so
#: `one_process.py` can run it as bash would (`Sandbox.shell_all`).
PLAIN_SCRIPT_CALL = re.compile(r"(?:\.venv/bin/)?swarmnav-[a-z-]+(?:\s[^|&;<>()$`\\*?#{}~!]*)?")
ONE_PROCESS = Path(__file__).with_name("one_process.py")
URL = re.compile(r"http://(?:localhost|127\.0\.0\.1):\d+/\S*")
READY_TIMEOUT_S = 180.0  # a fresh checkout compiles the simulator's kernels first
COMMAND_TIMEOUT_S = 180.0
STOP_TIMEOUT_S = 60.0


@dataclass
class Started:
    command: str
    process: subprocess.Popen[bytes]
    log: Path
    exit_codes: tuple[int, ...]

    def output(self) -> str:
        return self.log.read_text(encoding="utf-8", errors="replace")


@dataclass
class Sandbox:
    """A page's sandbox: its commands run in order; its servers stay up until `close`."""

    root: Path
    default_port: int  # the shared test server's, until the page starts its own
    port: int = 0
    services: list[Started] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    worker: subprocess.Popen[str] | None = None  # the page's one_process.py, once a plain call ran

    def __post_init__(self) -> None:
        self.port = self.default_port
        for entry in REPO.iterdir():
            if entry.name not in WRITTEN and entry.name != "clients":
                (self.root / entry.name).symlink_to(entry)
        (self.root / "docs" / "figures").mkdir(parents=True)
        for entry in (REPO / "clients").iterdir():
            if entry.name != "node":
                (self.root / "clients").mkdir(exist_ok=True)
                (self.root / "clients" / entry.name).symlink_to(entry)
        (self.root / "clients" / "node").mkdir(parents=True)
        for entry in (REPO / "clients" / "node").iterdir():
            if entry.name != "node_modules":
                (self.root / "clients" / "node" / entry.name).symlink_to(entry)

    @property
    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["PATH"] = f"{self.root / '.venv' / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        env.update(OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")
        for name in ("SWARMNAV_TOKEN", "SWARMNAV_TOKEN_FILE", "VIRTUAL_ENV"):
            env.pop(name, None)
        return env

    def adapt(self, command: str) -> str:
        return adapt(command, self.port)

    def adapt_snippet(self, text: str) -> str:
        return adapt_snippet(text, self.port)

    def shell(self, command: str) -> str:
        """Run one documented command to its end; its output. Long-running ones: `start`."""
        if program(command) in LONG_RUNNING:
            return self.start(command)
        adapted = self.adapt(command)
        result = subprocess.run(
            ["bash", "-euo", "pipefail", "-c", adapted],
            cwd=self.root,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=COMMAND_TIMEOUT_S,
        )
        return self._ran(adapted, result.returncode, result.stdout + result.stderr)

    def _ran(self, adapted: str, code: int, output: str) -> str:
        """Check a finished command (exit 0, what `MUST_PRINT` asks); keep its output."""
        assert code == 0, f"{adapted!r} exited {code}:\n{output[-4000:]}"
        must = MUST_PRINT.get(program(adapted))
        assert must is None or re.search(must, output), f"{adapted!r}: no {must!r} in\n{output[-4000:]}"
        self.outputs.append(output)
        return output

    def shell_all(self, commands: list[str]) -> list[str]:
        """`shell` each command in order, but plain calls of our console scripts
        (`PLAIN_SCRIPT_CALL`, not long-running) run in the page's one Python process
        (`one_process.py`: the imports the page's commands share, once); each command's output."""
        outputs: list[str] = []
        group: list[str] = []  # plain calls, as written
        for command in [*commands, ""]:
            plain = program(command) not in LONG_RUNNING and PLAIN_SCRIPT_CALL.fullmatch(self.adapt(command))
            if command and plain:
                group.append(command)
                continue
            if group:
                outputs += self._in_one_process([self.adapt(call) for call in group])
            group = []
            if command:
                outputs.append(self.shell(command))
        return outputs

    def _in_one_process(self, adapted: list[str]) -> list[str]:
        """Run plain calls in the page's `one_process.py` (started by the first): the
        interpreter and the imports the page's commands share, once a page."""
        if self.worker is None:
            with (self.root / ".log-one-process").open("wb") as log:
                self.worker = subprocess.Popen(
                    [sys.executable, str(ONE_PROCESS)],
                    cwd=self.root,
                    env=self.env,
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    stderr=log,
                    text=True,
                )
        assert self.worker.stdin is not None and self.worker.stdout is not None
        self.worker.stdin.write(json.dumps([shlex.split(command) for command in adapted]) + "\n")
        self.worker.stdin.flush()
        ready, _, _ = select.select([self.worker.stdout], [], [], COMMAND_TIMEOUT_S * len(adapted))
        answer = self.worker.stdout.readline() if ready else ""
        if not answer:
            self.worker.kill()
            self.worker.wait()
            log = (self.root / ".log-one-process").read_text(encoding="utf-8", errors="replace")
            self.worker = None
            raise AssertionError(f"{ONE_PROCESS.name} gave no answer to {adapted}:\n{log[-4000:]}")
        report = json.loads(answer)
        for command, code, output in zip(adapted, report["codes"], report["outputs"], strict=False):
            self._ran(command, code, output)
        assert len(report["codes"]) == len(adapted), report
        return report["outputs"]

    def run(self, argv: list[str]) -> str:
        """Run a program of the test's own (a snippet's interpreter); its stdout."""
        result = subprocess.run(
            argv, cwd=self.root, env=self.env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S
        )
        assert result.returncode == 0, f"{argv} exited {result.returncode}:\n{result.stderr[-4000:]}"
        return result.stdout

    def start(self, command: str) -> str:
        """Start a long-running command and wait until it shows it works: its ready line, and
        every local URL it prints answering 200. A server's port becomes the page's 50051."""
        kind = LONG_RUNNING[program(command)]
        adapted = self.adapt(command)
        log = self.root / f".log-{len(self.outputs)}-{time.monotonic_ns()}"
        with log.open("wb") as sink:
            process = subprocess.Popen(
                ["bash", "-euo", "pipefail", "-c", f"exec {adapted}"],
                cwd=self.root,
                env=self.env,
                stdout=sink,
                stderr=subprocess.STDOUT,
            )
        started = Started(adapted, process, log, kind.exit_codes)
        self.services.append(started)
        ready = self._wait_ready(started, kind.ready)
        if ready.groups() and ready.group(1) and not ready.group(1).startswith("http"):
            self.port = int(ready.group(1).rsplit(":", 1)[1])
        for url in URL.findall(started.output()):
            with urllib.request.urlopen(url, timeout=30) as response:
                assert response.status == 200, f"{adapted!r}: {url} answered {response.status}"
        self.outputs.append(started.output())
        return started.output()

    def _wait_ready(self, started: Started, ready: str) -> re.Match[str]:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while time.monotonic() < deadline:
            match = re.search(ready, started.output())
            if match:
                # a server prints its viewer's URL on the line after the address
                if "--viewer-port" in started.command and "viewer on" not in started.output():
                    time.sleep(0.1)
                    continue
                return match
            code = started.process.poll()
            assert code is None, f"{started.command!r} exited {code} before {ready!r}:\n{started.output()}"
            time.sleep(0.1)
        started.process.kill()
        raise AssertionError(f"{started.command!r}: no {ready!r} in {READY_TIMEOUT_S} s:\n{started.output()}")

    def _stop(self, started: Started) -> None:
        started.process.send_signal(signal.SIGINT)
        try:
            code = started.process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            started.process.kill()
            started.process.wait()
            raise AssertionError(
                f"{started.command!r}: still running {STOP_TIMEOUT_S} s after SIGINT"
            ) from None
        expected = started.exit_codes
        assert code in expected, (
            f"{started.command!r}: exited {code} after SIGINT, not {expected}:\n" + (started.output()[-4000:])
        )

    def close(self) -> None:
        """Stop the page's plain-call process, then its servers (newest first); each must exit cleanly."""
        errors = []
        if self.worker is not None:
            assert self.worker.stdin is not None
            self.worker.stdin.close()
            try:
                code = self.worker.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.worker.kill()
                code = self.worker.wait()
            self.worker = None
            if code != 0:
                errors.append(f"{ONE_PROCESS.name} exited {code} at the page's end")
        while self.services:
            started = self.services.pop()
            try:
                self._stop(started)
            except AssertionError as error:
                errors.append(str(error))
        assert not errors, "\n".join(errors)
