"""Shared fixtures: real swarmnav servers on free loopback ports, and stubs to call them.

- ``server`` / ``server_address`` / ``channel`` / ``stub``: one in-process server for
  the whole test session, default options except room for thousands of sessions (create
  your own sessions; closing them is optional).
- ``make_server(**options)``: a fresh in-process server with `ServerOptions` overrides
  (e.g. ``max_sessions=2``), stopped after the test.
- ``start_server_process(*args)``: the ``swarmnav-server`` command in a subprocess on
  port 0; returns a `ServerProcess` once it has printed its ``listening on`` line.

Under pytest-xdist (``make test``: a worker per core and one more) every session fixture runs once
per worker,
and the simulator's kernels are compiled (or loaded from numba's cache) once, before the
workers start. Something costly to build once per run, whichever worker asks first:
``run_shared.built_once``.
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import grpc
import pytest
from opt_in import left_out_lines
from server_command import server_command
from swarmnav.v1 import simulator_pb2_grpc
from swarmnav_server.cli.server import ViewedServer
from swarmnav_server.service import ServerOptions, SimulatorServer
from swarmnav_server.sim.scenario import Scenario

# A suite started in the background of a non-interactive shell (`make test &`) inherits
# SIGINT ignored, and so would every process it starts (an ignored signal stays ignored
# across exec): tests that stop a child with SIGINT, as a user's Ctrl-C, need the default.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# A developer's own token settings must not reach the servers and clients the tests start
# (tests of auth set them explicitly).
for _name in ("SWARMNAV_TOKEN", "SWARMNAV_TOKEN_FILE"):
    os.environ.pop(_name, None)
# One OpenMP thread, unless set, for torch in the test processes (the test modules import it
# after this) and for every process the tests start (trainers, servers): with two xdist
# workers, each process's pool of one thread per core spins against the others' (two tiny
# training runs side by side took three times as long).
os.environ.setdefault("OMP_NUM_THREADS", "1")

HOST = "127.0.0.1"
READY_PREFIX = "swarmnav-server listening on "
STARTUP_TIMEOUT_S = 180.0  # a fresh install compiles the kernels first (about 40 s here)
SHARED_MAX_SESSIONS = 4096  # tests need not close their sessions on the shared server


# The longest tests of measured runs (--durations; the deploy tests' server image, longer
# still, comes first by --dist loadgroup), longest first: xdist's workers start them first
# and the short ones fill in around them, instead of one worker running a long test alone
# at the end. A name that no longer exists is ignored; parameters all match.
LONG_TESTS_FIRST = (
    "tests/docs/test_doc_snippets.py::test_page_blocks_run",
    "tests/sim/test_worked_examples.py::test_the_examples_apply_and_add_an_observation_field_and_a_reward_term",
    "tests/sim/test_navmesh.py::test_paths_follow_the_paper_cost_corridor_on_random_rectangle_maps",
    "tests/deploy/test_remote_training.py::test_trainer_and_node_client_share_one_server",
    "tests/deploy/test_compose.py::test_every_service_command_runs_and_gets_healthy",
    "tests/trainer/test_train.py::test_reward_rises_when_collecting_from_two_servers",
    "tests/mlagents/test_mlagents_env.py::test_unity_environment_launches_steps_and_closes_the_env",
    "tests/trainer/test_eval_cli.py::test_the_committed_checkpoint_beats_navigate",
    "tests/service/test_server_group.py::test_a_busy_port_is_refused_by_a_group_and_a_group_port_by_a_lone_server",
    "tests/service/test_load_bench.py::test_load_bench_prints_every_figure_as_json",
    "tests/trainer/test_faults.py::test_a_trainer_killed_as_its_temporary_checkpoint_appears_resumes",
    "tests/trainer/test_local_server.py::test_the_local_server_stops_with_the_trainer",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under xdist, the tests of `NO_KERNEL_WAIT` first (they run while the kernels compile),
    then `LONG_TESTS_FIRST`, then the rest (a stable sort: each part keeps its order)."""
    if not hasattr(config, "workerinput"):
        return  # no workers: the order changes nothing
    rank = {name: place for place, name in enumerate(LONG_TESTS_FIRST)}
    items.sort(
        key=lambda item: (
            not item.nodeid.startswith(NO_KERNEL_WAIT),
            rank.get(item.nodeid.split("[", 1)[0], len(rank)),
        )
    )


#: Where the controller's warm-up writes its compile time once the kernels are in numba's cache.
KERNELS_READY = "SWARMNAV_TEST_KERNELS_READY"
#: Test files that call no compiled kernel of this checkout, neither in the test process nor in
#: a process they start: they run first and at once, on every worker, while the warm-up compiles
#: (else one of the two cores idles through the compile). Checked by running them with every
#: kernel's compiled code dropped before each test: none compiled or loaded one. A test that
#: calls a kernel anyway still passes, only compiling it beside the warm-up.
NO_KERNEL_WAIT = tuple(
    f"tests/{name}.py"
    for name in (
        "deploy/test_images",
        "deploy/test_k8s",
        "test_contract",
        "docs/test_links",
        "client/test_strict_json",
        "client/test_validation",
        "service/test_service_encoding",
        "service/test_service_spec",
        "viewer/test_protocol",
        "sim/test_scenario",
        "sim/test_resolve_scenario",
        "sim/test_metrics",
        "trainer/test_config_fuzz",
        "trainer/test_resolved_configs",
        "trainer/test_results_doc",
        "trainer/test_advantages",
        "trainer/test_bench_model",
        "trainer/test_model",
        "trainer/test_ppo",
        "trainer/test_reporting",
        "trainer/test_stacking",
        "trainer/test_threads",
    )
)
_WARM_UP = pytest.StashKey[subprocess.Popen]()
_WARM_UP_CODE = """import sys
from pathlib import Path
from swarmnav_server.sim.warmup import warm_up_kernels
done = Path(sys.argv[1])
seconds = -1.0
try:
    seconds = warm_up_kernels()
finally:
    done.with_suffix(".tmp").write_text(f"{seconds:.0f}")
    done.with_suffix(".tmp").rename(done)
"""


def pytest_sessionstart(session: pytest.Session) -> None:
    """With xdist workers to come, compile the kernels once, into numba's cache, in a process
    of its own beside the first tests.

    Otherwise, on a fresh clone, every worker and the first server processes the tests
    start would each compile the same kernels at the same time, on the same few cores. The
    workers (started by xdist's own, trylast, ``pytest_sessionstart``, after this one)
    inherit `KERNELS_READY`, and each waits for it before its first test that needs the
    kernels (`pytest_runtest_setup`); the tests of `NO_KERNEL_WAIT` run meanwhile.
    """
    config = session.config
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return  # an xdist worker, or no workers
    done = Path(tempfile.mkdtemp(prefix="swarmnav-warm-up-")) / "done"
    os.environ[KERNELS_READY] = str(done)
    config.stash[_WARM_UP] = subprocess.Popen([sys.executable, "-c", _WARM_UP_CODE, str(done)])


def pytest_sessionfinish(session: pytest.Session) -> None:
    """Report how long the warm-up compiled (a cached load takes about a second)."""
    process = session.config.stash.get(_WARM_UP, None)
    if process is None:
        return
    process.wait()
    done = Path(os.environ[KERNELS_READY])
    seconds = float(done.read_text()) if done.exists() else -1.0
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None and (seconds > 5.0 or seconds < 0):
        said = f"compiled in {seconds:.0f} s" if seconds >= 0 else "warm-up FAILED (each test compiled)"
        reporter.write_line(f"simulator kernels {said}, beside the first tests")


_kernels_waited = False


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter, config: pytest.Config) -> None:
    for line in left_out_lines(config):  # tests/opt_in.py: folders `make test` leaves out
        terminalreporter.write_line(line, yellow=True, bold=True)


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[object]:
    """In an xdist worker, wait once for the controller's warm-up (`pytest_sessionstart`),
    before the test's first fixture: a session or module fixture that starts a server
    warms the kernels up itself, and would otherwise compile them a second time beside
    the warm-up. Outside the test's own protocol, so outside its pytest-timeout (on a
    busy machine the compile beside the first tests can take longer than a test may)."""
    global _kernels_waited
    done = os.environ.get(KERNELS_READY)
    if not (_kernels_waited or done is None or item.nodeid.startswith(NO_KERNEL_WAIT)):
        deadline = time.monotonic() + STARTUP_TIMEOUT_S * 2
        while not Path(done).exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        _kernels_waited = True
    return (yield)


@pytest.fixture(scope="session")
def server() -> Iterator[SimulatorServer]:
    """The shared in-process server: default options but room for every test's sessions."""
    running = SimulatorServer(ServerOptions(host=HOST, port=0, max_sessions=SHARED_MAX_SESSIONS)).start()
    yield running
    running.stop(grace=1.0)


@pytest.fixture(scope="session")
def server_address(server: SimulatorServer) -> str:
    return server.address


@pytest.fixture(scope="session")
def channel(server_address: str) -> Iterator[grpc.Channel]:
    with grpc.insecure_channel(server_address) as ch:
        grpc.channel_ready_future(ch).result(timeout=10)
        yield ch


@pytest.fixture(scope="session")
def stub(channel: grpc.Channel) -> simulator_pb2_grpc.SimulatorServiceStub:
    return simulator_pb2_grpc.SimulatorServiceStub(channel)


@pytest.fixture
def make_server() -> Iterator[Callable[..., SimulatorServer]]:
    """Factory: ``make_server(max_sessions=2, ...)`` starts a server with those options.

    ``scenarios=`` replaces the built-in scenarios (a name → `Scenario` mapping);
    ``viewer_port=`` adds the browser viewer as ``swarmnav-server --viewer-port`` does
    (`ViewedServer`: its ``viewer`` attribute).
    """
    started: list[SimulatorServer] = []

    def make(
        scenarios: Mapping[str, Scenario] | None = None, viewer_port: int | None = None, **options: Any
    ) -> SimulatorServer:
        settings = ServerOptions(host=HOST, port=0, **options)
        running = ViewedServer(settings, scenarios, viewer_port=viewer_port).start()
        started.append(running)
        return running

    yield make
    for running in started:
        running.stop(grace=1.0)


@dataclass
class ServerProcess:
    """A running ``swarmnav-server`` subprocess."""

    process: subprocess.Popen[str]
    address: str
    stderr: IO[str]

    @property
    def port(self) -> int:
        return int(self.address.rsplit(":", 1)[1])

    def logs(self) -> str:
        """What the server has written to stderr so far."""
        self.stderr.flush()
        return Path(self.stderr.name).read_text(encoding="utf-8", errors="replace")


@pytest.fixture
def start_server_process() -> Iterator[Callable[..., ServerProcess]]:
    """Factory: ``start_server_process("--max-sessions", "4")`` → a ready `ServerProcess`."""
    running: list[ServerProcess] = []

    def start(*args: str) -> ServerProcess:
        stderr = tempfile.NamedTemporaryFile("w+", suffix=".log", encoding="utf-8")
        command = [*server_command(), "--host", HOST, "--port", "0", *args]
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=stderr, text=True)
        handle = ServerProcess(process, "", stderr)
        running.append(handle)
        handle.address = _ready_address(handle)
        return handle

    yield start
    for handle in running:
        if handle.process.poll() is None:
            handle.process.kill()
        handle.process.wait(timeout=10)
        handle.process.stdout.close()  # type: ignore[union-attr]
        handle.stderr.close()


def _ready_address(handle: ServerProcess) -> str:
    """Wait for the single ``listening on HOST:PORT`` line and return ``HOST:PORT``."""
    lines: queue.Queue[str] = queue.Queue()
    reader = threading.Thread(
        target=lambda: lines.put(handle.process.stdout.readline()),  # type: ignore[union-attr]
        daemon=True,
    )
    reader.start()
    try:
        line = lines.get(timeout=STARTUP_TIMEOUT_S)
    except queue.Empty:
        raise AssertionError(f"no ready line within {STARTUP_TIMEOUT_S} s:\n{handle.logs()}") from None
    assert line.startswith(READY_PREFIX), f"unexpected first line {line!r}:\n{handle.logs()}"
    return line[len(READY_PREFIX) :].strip()
