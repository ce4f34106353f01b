"""`swarmnav-bench rllib`: agent-steps/s sampled by 1, 2, ... RLlib env runners, and collected by
`swarmnav-train`'s own loop, against the same loopback servers in one run.

One `swarmnav-server` per env runner (the most asked for) is started here. RLlib's half runs in
a Python with ray[rllib] (`swarmnav.rllib.bench`, a subprocess: ray pins its own gymnasium, so
it usually lives in a venv of its own, ``.venv-rllib``); the trainer's half is
``swarmnav-train-bench train --collect-only`` (a subprocess of this Python) with one session
per server, the same shapes (N, W, frame stack, MLPs) and at least as many agent-steps as RLlib
sampled. Ray is never imported here.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path

import swarmnav
import yaml

from .grpc import SERVER_COMMAND, SERVER_READY, running

#: What to do when no Python with ray[rllib] is found.
NEEDS_RAY = (
    "swarmnav-bench rllib needs ray[rllib] (not one of swarmnav's extras: ray 2.61.0 pins gymnasium "
    "1.2.2): `make test-rllib` builds .venv-rllib with it (tests/rllib/requirements.txt), then pass "
    "--rllib-python .venv-rllib/bin/python (docs/rllib.md)"
)
RLLIB_VENV = ".venv-rllib"
PROBE_TIMEOUT_S = 300.0  # importing ray and torch on a busy machine


@dataclass(frozen=True)
class RllibBenchSettings:
    """The shapes and lengths of one `run`."""

    env_runners: tuple[int, ...] = (1, 2)
    scenario: str = "basic"
    agents: int = 20
    worlds: int = 1
    frame_stack: int = 3
    hidden_units: int = 64
    layers: int = 2
    seconds: float = 3.0
    fragment: int = 50  # env steps each env runner samples per round
    timeout_s: float = 900.0  # each subprocess


def client_path() -> str:
    """The folder holding the `swarmnav` package this Python imports (the checkout's
    ``clients/python`` for an editable install): RLlib's Python imports the same client."""
    return str(Path(swarmnav.__file__).resolve().parents[1])


def rllib_environ() -> dict[str, str]:
    """This environment with the client importable and Ray's workers at our priority (Ray
    renices them by 15 by default: on a busy machine they would be timed starving)."""
    path = os.pathsep.join(p for p in (client_path(), os.environ.get("PYTHONPATH", "")) if p)
    niceness = os.environ.get("RAY_worker_niceness", "0")
    return {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1", "RAY_DISABLE_USAGE_STATS": "1",
            "RAY_USAGE_STATS_ENABLED": "0", "RAY_worker_niceness": niceness}  # fmt: skip


def find_rllib_python(given: str | None) -> str:
    """``given``, else this Python where it has ray, else ``./.venv-rllib`` or the checkout's;
    RuntimeError(`NEEDS_RAY`) when the one picked cannot import `swarmnav.rllib`."""
    if given is None and importlib.util.find_spec("ray") is not None:
        given = sys.executable
    if given is None:
        checkout = Path(swarmnav.__file__).resolve().parents[3]
        found = [p / RLLIB_VENV / "bin" / "python" for p in (Path.cwd(), checkout)]
        given = next((str(p) for p in found if p.exists()), None)
    if given is None:
        raise RuntimeError(f"{NEEDS_RAY}; no {RLLIB_VENV} found and this Python has no ray")
    try:
        probe = subprocess.run([given, "-c", "import swarmnav.rllib"], capture_output=True, text=True,
                               env=rllib_environ(), timeout=PROBE_TIMEOUT_S)  # fmt: skip
    except (OSError, subprocess.TimeoutExpired) as error:
        raise RuntimeError(f"{NEEDS_RAY}; --rllib-python {given}: {error}") from None
    if probe.returncode != 0:
        last = (probe.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"{NEEDS_RAY}; --rllib-python {given} cannot import swarmnav.rllib: {last}")
    return given


def kill_session(session: int) -> None:
    """SIGKILL every process of session ``session`` (Linux ``/proc/PID/stat``'s 6th field): a
    subprocess past its time goes with Ray's workers, which have process groups of their own."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            fields = stat.read_text().rpartition(")")[2].split()  # after "PID (COMMAND)"
            if int(fields[3]) == session:
                os.kill(int(stat.parent.name), signal.SIGKILL)


def run_json(argv: Sequence[str], what: str, timeout_s: float, env: dict[str, str] | None = None) -> dict:
    """The last stdout line of ``argv`` as JSON; RuntimeError naming ``what`` with its stderr's
    end when it fails or runs past ``timeout_s`` (then with every process of its session)."""
    proc = subprocess.Popen(list(argv), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)  # fmt: skip
    try:
        stdout, stderr = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        kill_session(proc.pid)
        stdout, stderr = proc.communicate()
        raise RuntimeError(f"{what} ran past {timeout_s:g} s:\n{stderr[-4000:]}") from None
    finally:
        kill_session(proc.pid)  # whatever of Ray's outlived it
    lines = stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"{what} failed ({proc.returncode}):\n{stderr[-4000:]}")
    return json.loads(lines[-1])


def measure_rllib(python: str, servers: Sequence[str], settings: RllibBenchSettings) -> dict:
    """RLlib's half, in ``python``: `swarmnav.rllib.bench`'s result."""
    args = {
        "servers": list(servers), "env_runners": list(settings.env_runners), "seconds": settings.seconds,
        "env_config": {"scenario": settings.scenario, "agent_count": settings.agents,
                       "world_count": settings.worlds},
        "frame_stack": settings.frame_stack, "fragment": settings.fragment,
        "model": {"hidden_units": settings.hidden_units, "layers": settings.layers},
    }  # fmt: skip
    argv = [python, "-m", "swarmnav.rllib.bench", json.dumps(args)]
    return run_json(argv, "RLlib's sampling", settings.timeout_s, rllib_environ())


def measure_trainer(servers: Sequence[str], agent_steps: int, settings: RllibBenchSettings) -> dict:
    """`swarmnav-train-bench train --collect-only` on ``servers``, one session each, rollouts of
    one RLlib round's agent-steps (``fragment`` x N x W per server), enough of them to collect
    at least ``agent_steps``; one torch thread, as each env runner has."""
    buffer = settings.fragment * settings.agents * settings.worlds * len(servers)
    config = {
        "env": {"scenario": settings.scenario, "agents": settings.agents, "worlds": settings.worlds,
                "sessions": 1},
        "model": {"frame_stack": settings.frame_stack, "hidden_units": settings.hidden_units,
                  "layers": settings.layers},
        "ppo": {"buffer_size": buffer, "batch_size": buffer},
    }  # fmt: skip
    rollouts = max(2, math.ceil(agent_steps / buffer))
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="swarmnav-bench-rllib-") as file:
        yaml.safe_dump(config, file)
        file.flush()
        argv = [sys.executable, "-m", "swarmnav_trainer.cli.bench", "train", "--collect-only", "--json",
                "--config", file.name, "--threads", "1", "--updates", str(rollouts)]  # fmt: skip
        for address in servers:
            argv += ["--env", address]
        return run_json(argv, "swarmnav-train-bench's collection", settings.timeout_s)


def run(settings: RllibBenchSettings, rllib_python: str | None = None) -> dict:
    """Both halves on ``max(env_runners)`` fresh loopback servers; RuntimeError before any
    server starts when no Python with ray[rllib] is found (`NEEDS_RAY`) or this one lacks
    the trainer extra (the trainer's half)."""
    missing = [name for name in ("swarmnav_trainer", "torch") if importlib.util.find_spec(name) is None]
    if missing:
        raise RuntimeError(f"swarmnav-bench rllib needs the trainer extra for swarmnav-train's half "
                           f"({missing[0]} is not installed): pip install 'swarmnav[trainer]'")  # fmt: skip
    python = find_rllib_python(rllib_python)
    load_before = os.getloadavg()
    with ExitStack() as stack:
        servers = [stack.enter_context(running(SERVER_COMMAND, SERVER_READY))
                   for _ in range(max(settings.env_runners))]  # fmt: skip
        rllib = measure_rllib(python, servers, settings)
        rows = []
        for row in rllib["rows"]:
            count = row["env_runners"]
            trainer = measure_trainer(servers[:count], row["agent_steps"], settings)
            ratio = trainer["collect_agent_steps_per_s"] / row["agent_steps_per_s"]
            rows.append({"env_runners": count, "rllib": row, "trainer": trainer, "trainer_over_rllib": ratio})
    return {
        "settings": {**asdict(settings), "env_runners": list(settings.env_runners)},
        "rllib_python": python, "ray": rllib["ray"], "rllib_build_s": rllib["build_s"], "rows": rows,
        "cores": os.cpu_count(), "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
    }  # fmt: skip


def report(result: dict) -> str:
    s = result["settings"]
    lines = [
        f"rllib vs swarmnav-train collection: N={s['agents']}, W={s['worlds']}, {s['scenario']}, frame stack "
        f"{s['frame_stack']}, {s['layers']}x{s['hidden_units']} MLPs, one server per env runner (Ray "
        f"{result['ray']}, its algorithm built in {result['rllib_build_s']:.0f} s)",
        f"  {'env runners':>11}  {'RLlib':>10}  {'swarmnav-train':>14}  {'ratio':>5}",
    ]
    for row in result["rows"]:
        lines.append(
            f"  {row['env_runners']:>11}  {row['rllib']['agent_steps_per_s']:>10,.0f}  "
            f"{row['trainer']['collect_agent_steps_per_s']:>14,.0f}  {row['trainer_over_rllib']:>5.1f}"
        )
    before, after = result["load_average_before"][0], result["load_average_after"][0]
    lines.append(f"  (agent-steps/s, wall clock; {result['cores']} cores, 1-minute load average "
                 f"{before:.1f} before, {after:.1f} after)")  # fmt: skip
    return "\n".join(lines)
