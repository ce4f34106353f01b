"""Compile (or load from numba's cache) every kernel of the simulator before it is needed.

The kernels are ``numba.njit(cache=True)``: the first process after an install compiles
them, which takes tens of seconds on a small machine (about 40 s on 2 busy vCPUs), and
later processes load them in well under a second. A server that warms up before opening
its port answers its first ``Reset`` as fast as any other, instead of letting that call
run past the client's deadline.
"""

from __future__ import annotations

import time

import numpy as np

from .config import WorldConfig
from .scenario import builtin_scenarios
from .world import World

# Trials of two steps end (by timeout) at once, so the trial-restart kernels run too.
_WARM_UP_CONFIG = WorldConfig(max_trial_steps=2, mask_blocked_moves=True, mask_contact_moves=True)
_WARM_UP_STEPS = 3
_WARM_UP_AGENTS = 4


def warm_up_kernels() -> float:
    """Run tiny worlds through every compiled path; returns the seconds it took.

    The paths: one world (restarts inside the step kernel), two worlds (restarts from
    Python), two worlds on two threads (chunked stepping), the blocked- and contact-move masks,
    ORCA-backed a0 (``a0_mode: orca``), `World.place` and `NavMesh.locate`.
    """
    began = time.perf_counter()
    basic = builtin_scenarios()["basic"]
    orca = _WARM_UP_CONFIG.replace(mask_contact_moves=False, a0_mode="orca")
    for world_count, threads, config in (
        (1, 1, _WARM_UP_CONFIG),
        (2, 1, _WARM_UP_CONFIG),
        (2, 2, _WARM_UP_CONFIG),
        (1, 1, orca),
        (2, 2, orca),
    ):
        world = World(basic, config, _WARM_UP_AGENTS, world_count, seed=0, threads=threads)
        batch = world.reset()
        for _ in range(_WARM_UP_STEPS):
            batch = world.step(np.zeros(len(batch.decision_agents), dtype=np.int64))
        world.place(0, world.starts[0], world.goals[0])
        world.navmesh(0).locate(world.starts[:1])
    return time.perf_counter() - began


if __name__ == "__main__":  # `python -m swarmnav_server.sim.warmup`: fill numba's cache (the image does)
    print(f"simulator kernels ready in {warm_up_kernels():.1f} s")
