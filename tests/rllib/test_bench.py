"""``swarmnav-bench rllib``: RLlib's sampling with one and two env runners and swarmnav-train's
collection on the same servers, tiny settings, RLlib in the rllib venv."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from swarmnav_server.bench.rllib import kill_session, report

# Bounds, not figures: Ray, two env runners, an algorithm and two torch imports on a busy
# machine (at load 12 the default run took 252 s). The command bounds each of its three
# subprocesses by a quarter of the whole; the whole is bounded here, with the servers.
BENCH_TIMEOUT_S = 900
BENCH = [sys.executable, "-m", "swarmnav_server.cli.bench", "rllib"]
TINY = ["--agents", "4", "--seconds", "1", "--fragment", "20", "--hidden-units", "16", "--layers", "1"]


def bench(*args: str) -> subprocess.CompletedProcess[str]:
    # --timeout-s: the command's own bound on each of its subprocesses (it ends Ray's with them)
    argv = [*BENCH, *args, "--timeout-s", str(BENCH_TIMEOUT_S // 4)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        stdout, stderr = proc.communicate(timeout=BENCH_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        kill_session(proc.pid)  # the command and its servers
        stdout, stderr = proc.communicate()
        pytest.fail(f"swarmnav-bench rllib ran past {BENCH_TIMEOUT_S} s:\n{stderr[-8000:]}")
    return subprocess.CompletedProcess(argv, proc.returncode, stdout, stderr)


@pytest.fixture(scope="module")
def bench_run(rllib_python: Path, server_command: list[str]) -> dict:
    done = bench("--env-runners", "1,2", "--json", *TINY, "--rllib-python", str(rllib_python))
    assert done.returncode == 0, done.stderr[-8000:]
    return json.loads(done.stdout)


def test_one_and_two_env_runners_and_the_trainer_are_timed_on_the_same_servers(bench_run: dict) -> None:
    rows = bench_run["rows"]
    assert [row["env_runners"] for row in rows] == [1, 2]
    for row in rows:
        rllib, trainer = row["rllib"], row["trainer"]
        # every env runner stepped each round: fragment env steps x N agents
        assert rllib["agent_steps"] == rllib["rounds"] * 20 * 4 * row["env_runners"]
        assert rllib["agent_steps_per_s"] > 0 and rllib["seconds"] >= 1.0
        assert trainer["sessions"] == row["env_runners"] and trainer["agents_per_session"] == 4
        assert trainer["agent_steps"] >= rllib["agent_steps"] and trainer["collect_agent_steps_per_s"] > 0
        assert row["trainer_over_rllib"] == trainer["collect_agent_steps_per_s"] / rllib["agent_steps_per_s"]
    assert bench_run["ray"] == "2.61.0" and len(bench_run["load_average_before"]) == 3
    lines = report(bench_run).splitlines()
    assert lines[0].startswith("rllib vs swarmnav-train collection: N=4, W=1, basic")
    assert [line.split()[0] for line in lines[2:4]] == ["1", "2"]


def test_without_ray_it_says_what_to_install() -> None:
    done = bench("--env-runners", "1", *TINY, "--rllib-python", sys.executable)  # the main venv: no ray
    assert done.returncode == 2 and done.stdout == ""
    assert "needs ray[rllib]" in done.stderr and ".venv-rllib" in done.stderr, done.stderr
    assert "cannot import swarmnav.rllib" in done.stderr


def test_bad_env_runner_counts_are_refused_naming_the_option() -> None:
    done = bench("--env-runners", "1,0")
    assert done.returncode == 2 and "--env-runners" in done.stderr, done.stderr
