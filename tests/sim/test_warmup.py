"""`warm_up_kernels` enters every compiled kernel the simulator calls from Python, so a
server that warmed up compiles nothing later (its first Reset is as fast as any other)."""

from __future__ import annotations

import json
import subprocess
import sys

# Run in a fresh interpreter: the test process has entered most kernels already. Every
# numba dispatcher of `swarmnav_server.sim` is counted before and after a workload of every
# built-in scenario under several configs, thread counts and policies.
WORKLOAD = r"""
import importlib, json, pkgutil
import numpy as np
from numba.core.registry import CPUDispatcher
import swarmnav_server.sim as sim
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.evaluation import evaluate
from swarmnav_server.sim.policies import make_policy
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.warmup import warm_up_kernels
from swarmnav_server.sim.world import World

modules = [importlib.import_module(f"{sim.__name__}.{m.name}") for m in pkgutil.iter_modules(sim.__path__)]
kernels = {f"{m.__name__}.{k}": v for m in modules for k, v in vars(m).items()
           if isinstance(v, CPUDispatcher) and v.__module__ == m.__name__}
entered = lambda: {name: len(kernel.signatures) for name, kernel in kernels.items()}
warm_up_kernels()
after_warm_up = entered()
configs = (WorldConfig(), WorldConfig(mask_blocked_moves=True, mask_contact_moves=True, turn_unit="radians"),
           WorldConfig(observation="paper", mask_a0=True, max_trial_steps=5))
rng = np.random.default_rng(0)
for scenario in builtin_scenarios().values():
    for config in configs:
        for worlds, threads in ((1, 1), (3, 2)):
            world = World(scenario, config, None, worlds, seed=1, threads=threads)
            batch = world.reset()
            for _ in range(8):
                batch = world.step(np.array([rng.choice(np.flatnonzero(row)) for row in batch.action_mask]))
            world.navmesh(0).locate(world.starts[:2])
            world.place(0, world.starts[0], world.goals[0])
    evaluate(make_policy("navigate"), scenario, 6, 10, WorldConfig(max_trial_steps=20))
after_workload = entered()
print(json.dumps({
    "kernels": len(kernels),
    "warmed": sum(n > 0 for n in after_warm_up.values()),
    "entered later": {k: n for k, n in after_workload.items() if n != after_warm_up[k]},
}))
"""


def test_the_warm_up_enters_every_kernel_the_simulator_calls_from_python() -> None:
    done = subprocess.run([sys.executable, "-c", WORKLOAD], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["kernels"] > 20 and report["warmed"] > 0, report
    assert report["entered later"] == {}, report
