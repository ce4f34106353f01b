"""Every fenced block of README.md and docs/*.md is run, checked, or listed here with the
reason it cannot run on the test machine; a new block fails `test_every_block_is_classified`
until it is added to `CATALOGUE`.

A page's runnable blocks run in the page's order in one sandbox (`doc_sandbox`), against
the test session's server, or the server a block of the page starts (a later block's
`127.0.0.1:50051` or `SIM:50051` is that server). What the test changes in a command
(ports, sizes) is all in `doc_sandbox.adapt`.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from doc_blocks import PAGES, REPO, Block, all_blocks, commands, page_blocks, strip_comment, transcript
from doc_sandbox import PLAIN_SCRIPT_CALL, Sandbox, adapt, adapt_snippet, program


@dataclass(frozen=True)
class Shell:
    """Shell commands, run in order; long-running ones bounded (`doc_sandbox.LONG_RUNNING`).

    ``prepare``: commands the test runs first, for state an earlier page leaves (with why);
    ``expect``: regular expressions the block's output must match (what its comments promise).
    """

    prepare: tuple[str, ...] = ()
    why_prepare: str = ""
    expect: tuple[str, ...] = ()

    def check(self, block: Block, sandbox: Sandbox) -> None:
        output = "\n".join(sandbox.shell_all([*self.prepare, *commands(block.text)]))
        for pattern in self.expect:
            assert re.search(pattern, output), f"no {pattern!r} in the output:\n{output[-4000:]}"


@dataclass(frozen=True)
class Python:
    """A Python snippet, saved in the sandbox and run there (the address: the page's server)."""

    def check(self, block: Block, sandbox: Sandbox) -> None:
        (sandbox.root / "snippet.py").write_text(sandbox.adapt_snippet(block.text), encoding="utf-8")
        sandbox.run([sys.executable, "snippet.py"])


@dataclass(frozen=True)
class Node:
    """A Node.js snippet, saved as the file its first line names, run with node; ``stdout``:
    a regular expression its whole output must match."""

    file: str
    stdout: str

    def check(self, block: Block, sandbox: Sandbox) -> None:
        (sandbox.root / self.file).write_text(sandbox.adapt_snippet(block.text), encoding="utf-8")
        output = sandbox.run(["node", self.file])
        assert re.fullmatch(self.stdout, output), output


def _shape(line: str) -> str:
    """A printed line without its figures: what a transcript and a fresh run share."""
    return " ".join(re.sub(r"\d[\d,.]*", "#", line).split())


@dataclass(frozen=True)
class Console:
    """`$ command` lines, each with the output it printed once: run with small sizes, each
    must print the same lines but for the figures. ``skip``: program → why it is not run."""

    skip: tuple[tuple[str, str], ...] = ()

    def check(self, block: Block, sandbox: Sandbox) -> None:
        skipped = dict(self.skip)
        run = [
            (c, printed) for c, printed in transcript(block.text) if program(c).split(" ")[0] not in skipped
        ]
        outputs = sandbox.shell_all([command for command, _ in run])
        for (command, printed), output in zip(run, outputs, strict=True):
            fresh = [_shape(line) for line in output.splitlines() if line.strip()]
            assert fresh == [_shape(line) for line in printed], (
                f"$ {command} printed another layout:\n{output}\ndocumented:\n" + "\n".join(printed)
            )


@dataclass(frozen=True)
class ShippedYaml:
    """A YAML excerpt whose first line (`# PATH`) names the shipped file it must equal."""

    def check(self, block: Block, sandbox: Sandbox) -> None:
        path = REPO / block.text.split("\n", 1)[0].lstrip("# ").strip()
        shipped = yaml.safe_load(path.read_text(encoding="utf-8"))
        assert yaml.safe_load(block.text) == shipped, f"the excerpt differs from {path.relative_to(REPO)}"


@dataclass(frozen=True)
class NotRun:
    """Not run on the test machine, for ``reason``."""

    reason: str

    def check(self, block: Block, sandbox: Sandbox) -> None:
        pass


Check = Shell | Python | Node | Console | ShippedYaml | NotRun

NO_DOCKER = "Docker: no Docker engine on the test machine (tests/deploy checks the files)"
NO_K8S = "kubectl: no Kubernetes cluster on the test machine (tests/deploy/test_k8s.py checks the manifests)"
DIAGRAM = "a diagram, no code"
DIFF = "a worked-example diff: tests/sim/test_worked_examples.py applies it to a copy and runs it"
TRAIN_BENCH = (
    "times the paper's model (collection and 4 x 256 updates of 16,384 rows): tens of seconds "
    "here, and no flag makes it smaller but --config, which would time another model"
)

RLLIB = "needs ray[rllib], in a venv of its own (gymnasium 1.2.2); tests/rllib trains PPO the same way"
RLLIB_BENCH = "needs .venv-rllib (ray[rllib]); tests/rllib/test_bench.py runs the command with tiny settings"

CATALOGUE: dict[tuple[str, str], Check] = {
    ("README.md", "make train"): NotRun(
        "`make test` is the whole suite, this test in it; `make train` is the `swarmnav-train` "
        "command of README's Training block (test_make_train_is_the_readmes_command), run there"
    ),
    ("README.md", "python3 -m venv .venv && . .venv/bin/activate"): NotRun(
        "installs from PyPI and download.pytorch.org (minutes, the network); "
        "`make install` built the venv these tests run in"
    ),
    ("README.md", "trainer/ ┌──────────────────────────────────────────────────"): NotRun(DIAGRAM),
    ("README.md", "import numpy as np"): Python(),
    ("README.md", "// example.js in the repository root, after `npm ci` in clie"): Node(
        "example.js", r"\d+ observation values\n"
    ),
    ("README.md", ".venv/bin/swarmnav-train --config configs/basic.yaml --run-d"): Shell(),
    ("README.md", "docker compose up --build"): NotRun(NO_DOCKER),
    ("docs/architecture.md", "swarmnav_trainer | swarmnav_server.cli the commands; neither"): NotRun(DIAGRAM),
    ("docs/architecture.md", "diff --git a/server/swarmnav_server/sim/observation.py b/ser"): NotRun(DIFF),
    ("docs/architecture.md", "diff --git a/server/swarmnav_server/sim/config.py b/server/s"): NotRun(DIFF),
    ("docs/benchmarks.md", "$ swarmnav-bench sim --scenario basic --agents 80 --worlds 1"): Console(
        skip=(("swarmnav-train-bench", TRAIN_BENCH),)
    ),
    ("docs/benchmarks.md", "$ swarmnav-train-bench model --config configs/basic.yaml"): NotRun(TRAIN_BENCH),
    ("docs/benchmarks.md", "$ ROUNDS=6 SECONDS_PER_RUN=3 scripts/bench_sim_compare.sh 4f"): NotRun(
        "a recorded A/B run: the script checks out and compiles two trees (minutes)"
    ),
    ("docs/benchmarks.md", "git clone -b BRANCH REPO /tmp/clone && cd /tmp/clone"): NotRun(
        "times the whole suite from a fresh clone, this test in it (CI runs the same make test)"
    ),
    ("docs/deployment.md", "docker build --target server -t swarmnav-server:0.1.0 ."): NotRun(NO_DOCKER),
    ("docs/deployment.md", ".venv/bin/swarmnav-server --host 0.0.0.0 --port 50051"): Shell(),
    ("docs/deployment.md", ".venv/bin/swarmnav-health SIM:50051"): Shell(expect=(r"(?m): SERVING$",)),
    ("docs/deployment.md", "cd clients/node && npm ci && node examples/navigate.js --add"): Shell(),
    ("docs/deployment.md", "python3 -c 'import secrets; print(secrets.token_urlsafe(32))"): Shell(),
    ("docs/deployment.md", "from swarmnav import Client"): Python(),
    ("docs/deployment.md", "mkdir -p certs && printf 'subjectAltName=DNS:swarmnav-sim\\n'"): NotRun(NO_K8S),
    ("docs/deployment.md", "kubectl apply -f deploy/k8s/server.yaml"): NotRun(NO_K8S),
    ("docs/mlagents.md", "python3.11 -m venv .venv-mlagents && .venv-mlagents/bin/pip "): NotRun(
        "installs mlagents-envs from PyPI (minutes, the network); tests/mlagents/conftest.py builds "
        "the same venv from the same requirements file"
    ),
    ("docs/mlagents.md", "import numpy as np"): NotRun(
        "needs mlagents_envs, in a venv of its own (protobuf 3.20); tests/mlagents drives "
        "swarmnav-mlagents-env through the same UnityEnvironment calls"
    ),
    ("docs/protocol.md", ".venv/bin/swarmnav-server --host 127.0.0.1 --port 50051"): Shell(),
    ("docs/rllib.md", "python3.11 -m venv .venv-ray"): NotRun(
        "installs ray[rllib] from PyPI (minutes, the network); tests/rllib/conftest.py builds the "
        "same venv from the same requirements file"
    ),
    ("docs/rllib.md", ".venv-ray/bin/python examples/rllib_ppo.py"): NotRun(RLLIB),
    ("docs/rllib.md", "from swarmnav.rllib import ppo_config"): NotRun(RLLIB),
    ("docs/rllib.md", "swarmnav-bench rllib --env-runners 1,2 --rllib-python .venv-"): NotRun(RLLIB_BENCH),
    ("docs/benchmarks.md", "$ swarmnav-bench rllib --env-runners 1,2 --rllib-python .ven"): NotRun(
        RLLIB_BENCH
    ),
    ("docs/results.md", ".venv/bin/swarmnav-eval --checkpoint checkpoints/basic-hybri"): Shell(),
    ("docs/results.md", "swarmnav-tables --checkpoint hybrid=checkpoints/basic-hybrid"): Shell(),
    ("docs/training.md", ".venv/bin/swarmnav-train --config configs/basic.yaml"): Shell(
        prepare=(".venv/bin/swarmnav-train --config configs/basic.yaml --run-dir runs/basic",),
        why_prepare="`--run-dir runs/basic --resume` continues README's run (`make train`)",
    ),
    ("docs/training.md", "# configs/pure_rl.yaml"): ShippedYaml(),
    ("docs/training.md", "swarmnav-train: U updates, S agent-steps in H:MM:SS; checkpo"): NotRun(
        "what a stopped run prints (tests/trainer/test_clean_stop.py stops a real run and reads it)"
    ),
    ("docs/viewer.md", ".venv/bin/swarmnav-server --viewer-port 8080"): Shell(),
    ("docs/viewer.md", ".venv/bin/swarmnav-eval --checkpoint checkpoints/basic-hybri"): Shell(),
}


def _page_name(page: Path) -> str:
    return str(page.relative_to(REPO))


def test_every_block_is_classified() -> None:
    unlisted = [block.where() for block in all_blocks() if block.key not in CATALOGUE]
    assert not unlisted, "add these blocks to CATALOGUE (run, check or NotRun with why): " + "; ".join(
        unlisted
    )


def test_the_catalogue_lists_no_block_that_is_gone() -> None:
    keys = {block.key for block in all_blocks()}
    assert not [key for key in CATALOGUE if key not in keys]


def test_every_block_names_its_language() -> None:
    """A bare fence is ambiguous: output and diagrams are ```text, commands ```bash or ```console."""
    bare = [block.where() for block in all_blocks() if not block.language]
    assert not bare, "tag these fences: " + "; ".join(bare)


def test_keys_are_unique_within_a_page() -> None:
    keys = [block.key for block in all_blocks()]
    assert len(keys) == len(set(keys)), [key for key in keys if keys.count(key) > 1]


def test_make_train_is_the_readmes_command() -> None:
    shown = subprocess.run(
        ["make", "--no-print-directory", "-n", "-o", "install", "train"], cwd=REPO, capture_output=True,
        text=True, timeout=60, check=True,
    ).stdout.splitlines()  # fmt: skip
    readme = [b for b in page_blocks(REPO / "README.md") if "# = make train" in b.text]
    assert readme
    documented = strip_comment(commands(readme[0].text)[0])
    assert shown and shown[-1].rstrip().endswith(documented), shown


def test_adapt_changes_only_ports_and_sizes() -> None:
    assert adapt(".venv/bin/swarmnav-health SIM:50051   # prints SERVING", 4321) == (
        ".venv/bin/swarmnav-health 127.0.0.1:4321   # prints SERVING"
    )
    assert adapt(".venv/bin/swarmnav-server --host 0.0.0.0 --port 50051", 1) == (
        ".venv/bin/swarmnav-server --host 0.0.0.0 --port 0"
    )
    assert adapt("swarmnav-tables --trials 20000 --json x.json  # a comment", 1) == (
        "swarmnav-tables --trials 1 --json x.json --max-steps 50 --scenario basic"
    )
    assert adapt("swarmnav-bench load --clients 16 --seconds 30", 1) == (
        "swarmnav-bench load --clients 2 --seconds 0.5 --baseline-seconds 0.5"
    )
    assert adapt("cd clients/node && npm ci", 1) == "cd clients/node && npm ci"
    assert adapt("swarmnav-train --run-dir r --resume", 1) == (
        "swarmnav-train --run-dir r --resume --ppo.buffer_size 256 --ppo.batch_size 128 --ppo.epochs 1 "
        "--model.hidden_units 16 --model.layers 1 --run.total_steps 512 --validation.trials 1 "
        "--validation.max_steps 20"
    )
    assert adapt_snippet('Client("SIM:50051")\nfor _ in range(1000):\nfor (i = 0; i < 1000; i++)', 7) == (
        'Client("127.0.0.1:7")\nfor _ in range(20):\nfor (i = 0; i < 20; i++)'
    )


def _runnable_pages() -> list[str]:
    return [
        _page_name(page)
        for page in PAGES
        if any(not isinstance(CATALOGUE.get(b.key), NotRun) for b in page_blocks(page))
    ]


@pytest.mark.parametrize("page", _runnable_pages())
def test_page_blocks_run(page: str, server_address: str, tmp_path: Path) -> None:
    sandbox = Sandbox(tmp_path, default_port=int(server_address.rsplit(":", 1)[1]))
    checks: list[tuple[Block, Callable[[Block, Sandbox], None]]] = [
        (block, CATALOGUE[block.key].check) for block in page_blocks(REPO / page) if block.key in CATALOGUE
    ]
    try:
        for block, check in checks:
            try:
                check(block, sandbox)
            except AssertionError as error:
                raise AssertionError(f"{block.where()}: {error}") from None
    finally:
        sandbox.close()


def test_a_transcript_compares_layouts_not_figures() -> None:
    parsed = transcript("$ swarmnav-bench sim\nsim: 1,252,810 agent-steps/s  (N=80)\n\n$ other\n")
    assert parsed == [("swarmnav-bench sim", ["sim: 1,252,810 agent-steps/s  (N=80)"]), ("other", [])]
    assert _shape("sim: 1,252,810 agent-steps/s  (N=80)") == _shape("sim: 535,116 agent-steps/s (N=8)")
    assert _shape("  errors    0") != _shape("  failures  0")


def test_a_pages_plain_script_calls_share_a_process_and_keep_their_exit_codes(tmp_path: Path) -> None:
    assert PLAIN_SCRIPT_CALL.fullmatch(".venv/bin/swarmnav-eval --checkpoint a=b.pt --trials 1")
    for shell_syntax in (
        "cd x && swarmnav-eval",
        "swarmnav-health x  # SERVING",
        "swarmnav-eval > out",
        "FOO=1 swarmnav-eval",
    ):
        assert not PLAIN_SCRIPT_CALL.fullmatch(shell_syntax), shell_syntax
    sandbox = Sandbox(tmp_path, default_port=1)
    outputs = sandbox.shell_all(["swarmnav-health --help", "swarmnav-bench --help"])
    worker = sandbox.worker
    assert worker is not None
    assert sandbox.shell_all(["swarmnav-eval --help"])[0].startswith("usage: swarmnav-eval")
    assert sandbox.worker is worker  # a later block's calls: the same process
    assert [output.split(" ", 2)[1] for output in outputs] == ["swarmnav-health", "swarmnav-bench"], outputs
    with pytest.raises(
        AssertionError,
        match=r"'swarmnav-health --no-such-flag' exited 2:\n(?s:.*)unrecognized arguments: --no-such-flag",
    ):
        sandbox.shell_all(
            ["swarmnav-health --help", "swarmnav-health --no-such-flag", "swarmnav-health --help"]
        )
    assert len(sandbox.outputs) == 4  # the failed call's output is not kept, and none after it ran
    sandbox.close()
    assert worker.returncode == 0
