"""The worked examples of docs/architecture.md apply to this tree, touch no more places than
they claim, and do what they say once applied (to a copy of the package)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.observation import observation_size

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "architecture.md"
EXAMPLE = re.compile(
    r"^### (?P<title>.+?): (?P<places>\d+) places?\n.*?```diff\n(?P<diff>.*?)```", re.MULTILINE | re.DOTALL
)

# Run on the patched copy: a World whose agents 1, 3, 5 move backward and 0, 2, 4 stay, once
# without the new reward term and once with it.
RUN = r"""
import json
import numpy as np
import swarmnav_server
from swarmnav_server.sim.config import RewardConfig, WorldConfig
from swarmnav_server.sim.kinematics import BACKWARD, STAY
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World

actions = np.where(np.arange(6) % 2, BACKWARD, STAY)
runs = []
for backward in (0.0, -0.25):
    config = WorldConfig(rewards=RewardConfig(backward=backward))
    world = World(builtin_scenarios()["basic"], config, 6, seed=0)
    world.reset()
    runs.append((world, world.step(actions)))
(world, batch), (_, penalised) = runs
headings = world.headings.reshape(-1)
compass = np.stack([np.cos(headings), np.sin(headings)], axis=1)
print(json.dumps({
    "module": swarmnav_server.__file__,
    "size": world.spec.observation_size,
    "fields": [f.name for f in world.spec.observation_fields],
    "compass_error": float(np.abs(batch.observations[:, -2:] - compass).max()),
    "reward_change": (penalised.rewards - batch.rewards).tolist(),
    "backward": (actions == BACKWARD).tolist(),
    "ended": batch.terminal_agents.tolist(),
}))
"""


def examples() -> dict[str, tuple[int, str]]:
    """Title -> (places claimed, unified diff) of each example."""
    section = DOC.read_text().split("\n## Worked examples\n", 1)[1].split("\n## ", 1)[0]
    return {m["title"]: (int(m["places"]), m["diff"]) for m in EXAMPLE.finditer(section)}


def hunks(diff: str) -> int:
    return sum(line.startswith("@@ ") for line in diff.splitlines())


def test_each_example_touches_at_most_four_places_as_its_title_says():
    found = examples()
    assert sorted(found) == ["Add a reward term", "Add a sensor field"], found.keys()
    for title, (places, diff) in found.items():
        assert hunks(diff) == places <= 4, (title, hunks(diff), places)


def test_the_examples_apply_and_add_an_observation_field_and_a_reward_term(tmp_path: Path):
    # The copy keeps numba's cache of the modules the patches leave alone (same source
    # stamps); the patched modules' kernels compile again.
    shutil.copytree(ROOT / "server" / "swarmnav_server", tmp_path / "server" / "swarmnav_server")
    for title, (_, diff) in examples().items():
        patch = tmp_path / f"{title}.diff"
        patch.write_text(diff)
        for check in (["--check"], []):
            command = ["git", "apply", *check, patch.name]
            done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True)
            assert done.returncode == 0, (title, done.stderr)
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "server")}
    env["SWARMNAV_SCENARIOS"] = str(ROOT / "scenarios")
    done = subprocess.run([sys.executable, "-c", RUN], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["module"].startswith(str(tmp_path)), report["module"]  # the patched copy ran
    assert report["size"] == observation_size(WorldConfig()) + 2
    assert report["fields"][-1] == "heading"
    assert report["compass_error"] < 1e-6
    kept = [a for a in range(6) if a not in report["ended"]]
    moved_back = [a for a in kept if report["backward"][a]]
    assert moved_back, report
    for a in kept:
        expected = -0.25 if report["backward"][a] else 0.0
        assert abs(report["reward_change"][a] - expected) < 1e-6, (a, report)
