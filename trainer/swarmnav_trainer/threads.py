"""How many intra-op threads torch gets: one per core that other processes leave idle.

torch's threads spin-wait for each other at the end of every parallel region, so a thread
on a core that another process keeps busy stalls all of them: one PPO update can take
several times as long on two threads beside one busy process as on one thread. With
``run.torch_threads: 0`` the trainer samples ``/proc/stat`` for `SAMPLE_S` before it
starts and takes one thread per core of its CPU affinity that was busy less than
`BUSY_SHARE` of that time (at least one, at most torch's own default).
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

PROC_STAT = Path("/proc/stat")
SAMPLE_S = 0.3  # how long the cores are watched
BUSY_SHARE = 0.5  # a core busy more than this share of the sample is left to whoever uses it


@dataclass(frozen=True)
class CoreTimes:
    """One core's jiffies since boot: busy (user, nice, system, irq, softirq, steal) and all."""

    busy: int
    total: int


def read_core_times(path: str | Path = PROC_STAT) -> dict[int, CoreTimes]:
    """Each core's times from a ``/proc/stat`` file, keyed by core number ("cpuN" lines).

    Raises:
        OSError: the file cannot be read.
        ValueError: a cpuN line is not numbers.
    """
    cores: dict[int, CoreTimes] = {}
    for line in Path(path).read_text(encoding="ascii").splitlines():
        name, *fields = line.split()
        if not (name.startswith("cpu") and name[3:].isdigit()):
            continue
        ticks = [int(field) for field in fields[:8]]  # guest time is already counted in user
        idle = sum(ticks[3:5])  # idle, iowait
        cores[int(name[3:])] = CoreTimes(sum(ticks) - idle, sum(ticks))
    return cores


def busy_shares(before: dict[int, CoreTimes], after: dict[int, CoreTimes]) -> dict[int, float]:
    """The share of the time between two readings that each core was busy (0 if no tick passed)."""
    shares = {}
    for core, end in after.items():
        start = before.get(core)
        if start is None:
            continue
        ticks = end.total - start.total
        shares[core] = (end.busy - start.busy) / ticks if ticks > 0 else 0.0
    return shares


@dataclass(frozen=True)
class ThreadPick:
    """A thread count and why: printed by the trainer and the model benchmark."""

    threads: int
    reason: str


def pick_threads(
    shares: dict[int, float], cores: set[int], limit: int, busy_share: float = BUSY_SHARE
) -> ThreadPick:
    """One thread per core of ``cores`` busy less than ``busy_share``; at least 1, at most ``limit``.

    A core missing from ``shares`` (no reading) counts as idle.
    """
    idle = sum(1 for core in cores if shares.get(core, 0.0) < busy_share)
    threads = max(1, min(idle, limit))
    busy = len(cores) - idle
    reason = f"{idle} of {len(cores)} cores idle" + (f", {busy} busy with other work" if busy else "")
    if idle > limit:
        reason += f"; torch's default is {limit}"
    return ThreadPick(threads, reason)


def sample_and_pick(
    limit: int, path: str | Path = PROC_STAT, sample_s: float = SAMPLE_S, cores: set[int] | None = None
) -> ThreadPick:
    """Watch the cores for ``sample_s`` (reading ``path`` before and after) and `pick_threads`.

    Where the file cannot be read (not Linux), torch's default ``limit`` is kept.
    """
    cores = set(os.sched_getaffinity(0)) if cores is None else cores
    try:
        before = read_core_times(path)
        time.sleep(sample_s)
        after = read_core_times(path)
    except (OSError, ValueError) as error:
        return ThreadPick(limit, f"torch's default: {path} unreadable ({error})")
    return pick_threads(busy_shares(before, after), cores, limit)


@functools.cache
def torch_default_threads() -> int:
    """torch's own intra-op thread count, as it was before this process first changed it."""
    import torch

    return torch.get_num_threads()


def choose_threads(configured: int, source: str = "run.torch_threads") -> ThreadPick:
    """``run.torch_threads`` (or the flag named by ``source``) resolved: N as given, 0 picked
    by `sample_and_pick`."""
    if configured:
        return ThreadPick(configured, f"set by {source}")
    return sample_and_pick(torch_default_threads())


@contextlib.contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """torch's intra-op threads set to ``count`` inside the block, restored after it."""
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


#: In-process evaluation (`swarmnav-eval`, `swarmnav-tables`) runs torch on one thread: a
#: step's batch is one world's agents, a few hundred rows at most, too few for a second
#: thread to help, and a second thread on a busy core stalls the first at every layer.
INFERENCE_THREADS = 1


def inference_threads(uses_torch: bool) -> contextlib.AbstractContextManager[None]:
    """`torch_threads` (`INFERENCE_THREADS`) for a run that acts with a checkpoint; nothing
    (and no torch import) for one that does not."""
    return torch_threads(INFERENCE_THREADS) if uses_torch else contextlib.nullcontext()
