"""The torch thread picker: one thread per core that other work leaves idle, from /proc/stat."""

from __future__ import annotations

import sys

import pytest
from swarmnav_trainer.threads import (
    INFERENCE_THREADS,
    CoreTimes,
    ThreadPick,
    busy_shares,
    choose_threads,
    inference_threads,
    pick_threads,
    read_core_times,
    sample_and_pick,
    torch_default_threads,
)

# cpu  user nice system idle iowait irq softirq steal guest guest_nice
STAT = """cpu  {total}
cpu0 {cpu0} 0 0
cpu1 {cpu1} 0 0
intr 1625385 0 0
ctxt 42
"""


def stat_file(path, cpu0: str, cpu1: str):
    path.write_text(STAT.format(total="1 2 3 4 5 6 7 8", cpu0=cpu0, cpu1=cpu1), encoding="ascii")
    return path


def test_core_times_count_idle_and_iowait_as_idle_and_steal_as_busy(tmp_path):
    path = stat_file(tmp_path / "stat", "10 1 5 100 4 1 2 7", "0 0 0 50 0 0 0 0")
    assert read_core_times(path) == {0: CoreTimes(busy=26, total=130), 1: CoreTimes(busy=0, total=50)}


def test_a_core_kept_busy_by_another_process_gets_no_thread(tmp_path):
    before = read_core_times(stat_file(tmp_path / "before", "1000 0 0 1000 0 0 0 0", "500 0 0 1500 0 0 0 0"))
    # over the sample cpu0 ran `yes` (30 ticks of 30), cpu1 idled (2 of 30 busy)
    after = read_core_times(stat_file(tmp_path / "after", "1028 0 2 1000 0 0 0 0", "501 0 1 1528 0 0 0 0"))
    shares = busy_shares(before, after)
    assert shares == pytest.approx({0: 1.0, 1: 2 / 30})
    pick = pick_threads(shares, {0, 1}, limit=2)
    assert pick.threads == 1 and pick.reason == "1 of 2 cores idle, 1 busy with other work"


def test_idle_cores_each_get_a_thread_up_to_torchs_default_and_busy_ones_leave_one():
    assert pick_threads({0: 0.1, 1: 0.0, 2: 0.2, 3: 0.3}, {0, 1, 2, 3}, limit=2).threads == 2
    assert "torch's default is 2" in pick_threads({0: 0.0, 1: 0.0, 2: 0.0}, {0, 1, 2}, limit=2).reason
    assert pick_threads({0: 0.9, 1: 0.95}, {0, 1}, limit=2).threads == 1  # never 0
    assert pick_threads({0: 0.9, 1: 0.0, 2: 0.0}, {1, 2}, limit=4).threads == 2  # only the affinity's cores


def test_sampling_a_real_file_and_an_unreadable_one(tmp_path):
    path = stat_file(tmp_path / "stat", "1 0 0 1 0 0 0 0", "1 0 0 1 0 0 0 0")  # no tick passes: idle
    assert sample_and_pick(2, path, sample_s=0.0, cores={0, 1}).threads == 2
    missing = sample_and_pick(3, tmp_path / "missing", sample_s=0.0, cores={0, 1})
    assert missing.threads == 3 and "unreadable" in missing.reason


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/stat")
def test_a_configured_count_is_kept_and_0_is_picked_from_this_machine():
    assert choose_threads(3) == ThreadPick(3, "set by run.torch_threads")
    picked = choose_threads(0)
    assert 1 <= picked.threads <= torch_default_threads()
    assert "cores idle" in picked.reason


def test_evaluation_acts_on_one_torch_thread_and_restores_the_count():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    with inference_threads(True):
        assert torch.get_num_threads() == INFERENCE_THREADS == 1
    assert torch.get_num_threads() == before
    with inference_threads(False):  # a built-in policy: torch left alone
        assert torch.get_num_threads() == before
