"""The server image, run: its own HEALTHCHECK passes inside it within seconds (kernels compiled
at build time), the Python and Node.js clients drive it from the host, it stops cleanly on
SIGTERM; it holds no torch, runs as a non-root user, and its console scripts work."""

from __future__ import annotations

import json
import subprocess
import time
import tomllib

import swarmnav
from node_example import node_command
from podman_cli import REPO, Images, Podman

WARM_START_S = 30.0  # a start that compiles the kernels takes 40 s or more, a warm one 1-2 s
SCRIPTS = sorted(tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"])
EXTRA = "needs the trainer extra (torch is not installed): pip install 'swarmnav[trainer]'"
#: A command of the trainer extra doing real work, and its arguments (moved from the host-replay
#: test of a ``.[server]`` install): each must say it needs the trainer extra and write nothing.
NEEDS_TORCH = {
    "swarmnav-train": ["--run-dir", "run"],
    "swarmnav-export": ["checkpoint.pt", "policy.pt"],
    "swarmnav-eval": ["--checkpoint", "checkpoint.pt"],
    "swarmnav-train-bench": ["model", "--repeats", "1"],
}
#: Run inside the image as its user: every console script's ``--help``, then `NEEDS_TORCH`.
PROBE = """
import importlib.util, json, os, subprocess, sys, tempfile
scripts, needs = json.loads(sys.argv[1]), json.loads(sys.argv[2])
os.chdir(tempfile.mkdtemp())
open("checkpoint.pt", "wb").write(b"never read")
def run(argv):
    done = subprocess.run(argv, capture_output=True, text=True)
    return [done.returncode, done.stdout[:300], done.stderr[-300:]]
print(json.dumps({"torch": importlib.util.find_spec("torch") is not None, "uid": os.getuid(),
                  "help": {s: run([s, "--help"]) for s in scripts},
                  "needs": {s: run([s, *a]) for s, a in needs.items()}, "run_dir": os.path.exists("run")}))
"""


def test_healthy_at_once_driven_from_the_host_and_stopped_cleanly(images: Images, podman: Podman) -> None:
    """Started as a user starts it (a published port); the HEALTHCHECK passes within seconds."""
    name = "swarmnav-test-server"
    podman.run("rm", "--force", name, check=False)
    began = time.monotonic()
    podman.run("run", "--detach", "--name", name, "--publish", "127.0.0.1::50051", images.server)
    try:
        podman.wait_healthy([name], WARM_START_S)
        print(f"server container healthy {time.monotonic() - began:.1f} s after podman run")
        port = podman.out("port", name, "50051/tcp").rsplit(":", 1)[1]
        drive(f"127.0.0.1:{port}")
        podman.wait_healthy([name], 0.0)  # still healthy after the clients
        podman.run("stop", "--time", "15", name, timeout=60)
        assert podman.out("inspect", "--format", "{{.State.ExitCode}}", name) == "0"
        assert "stopped" in podman.logs(name)
    finally:
        podman.run("rm", "--force", name, check=False)


def drive(address: str) -> None:
    """The Python client (scenarios, reset, 200 steps, close), then navigate.js for 200 steps."""
    with swarmnav.Client(address) as client:
        builtin = sorted(path.stem for path in (REPO / "scenarios").glob("*.yaml"))
        assert sorted(s.name for s in client.list_scenarios()) == builtin
        client.reset("basic", agent_count=20, seed=3)
        for _ in range(200):
            decision, _terminal = client.step()
        assert client.step_index == 200 and len(decision.agent_id) > 0
    node = subprocess.run(node_command("--address", address, "--agents", "20", "--steps", "200", "--json"),
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert node.returncode == 0, node.stderr
    assert json.loads(node.stdout)["steps"] == 200


def test_no_torch_a_non_root_user_and_every_console_script(images: Images, podman: Podman) -> None:
    assert podman.out("image", "inspect", "--format", "{{.Config.User}}", images.server) == "swarmnav"
    probe = podman.out("run", "--rm", images.server, "python", "-c", PROBE, json.dumps(SCRIPTS),
                       json.dumps(NEEDS_TORCH), timeout=300)  # fmt: skip
    found = json.loads(probe.splitlines()[-1])
    assert found["torch"] is False, "torch is in the server image"
    assert found["uid"] != 0
    for script, (code, out, err) in found["help"].items():
        assert code == 0 and out.startswith("usage:"), f"{script} --help: exit {code}\n{out}{err}"
    for script, result in found["needs"].items():
        assert result == [2, "", f"{script} {EXTRA}\n"], script
    assert found["run_dir"] is False, "a trainer command wrote its run dir"
