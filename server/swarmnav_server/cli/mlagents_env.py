"""`swarmnav-mlagents-env`: a swarmnav world that ML-Agents' trainer drives as a Unity player.

``UnityEnvironment(file_name=<path of this command>)`` starts it with the arguments
mlagents_envs gives a Unity executable (``--mlagents-port N``, ``-nographics
-batchmode`` with ``no_graphics``, ``-logFile PATH`` with ``log_folder``, then the
user's ``additional_args``, which is where ours go). With ``file_name=None`` a user
starts it by hand (``--mlagents-port`` defaults to 5004, UnityEnvironment's editor
port), before or after the trainer. It dials the trainer, serves RESET and STEP until
the trainer closes, then exits 0; SIGTERM or SIGINT also end it with 0; a broken
protocol, a connection that never comes or settings that cannot be built exit 1.
Other Unity player arguments (``-screen-width 84``, ...) are accepted and ignored.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from importlib import metadata

from swarmnav.cli_args import dial_port, positive_int

from ..mlagents.communicator import Communicator, CommunicatorError
from ..mlagents.player import DEFAULT_BEHAVIOR_NAME, Player, PlayerError
from ..mlagents.settings import EnvSettings
from ..sim.config import ACTION_MODES, OBSERVATION_PRESETS, ConfigError, WorldConfig
from ..sim.scenario import ScenarioError, resolve_scenario

EDITOR_PORT = 5004  # UnityEnvironment.DEFAULT_EDITOR_PORT
LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
LOG = logging.getLogger("swarmnav_server.mlagents")


def _seed(text: str) -> int:
    value = int(text)
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"must be in [0, 2**32), got {text}")
    return value


def _seconds(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="swarmnav-mlagents-env", description=__doc__.splitlines()[0], allow_abbrev=False
    )
    unity = p.add_argument_group("Unity player arguments (what mlagents_envs passes)")
    unity.add_argument("--mlagents-port", type=dial_port, default=EDITOR_PORT,
                       help="the trainer's port (default %(default)s, the editor port)")
    unity.add_argument("-nographics", action="store_true", help="accepted; nothing is rendered anyway")
    unity.add_argument("-batchmode", action="store_true", help="accepted; there is no window anyway")
    unity.add_argument("-logFile", "-logfile", dest="log_file", metavar="PATH",
                       help="write the log here ('-': stdout) instead of stderr")
    ours = p.add_argument_group("swarmnav (pass them in UnityEnvironment's additional_args)")
    ours.add_argument("--scenario", default="basic", help="built-in name or YAML file (default %(default)s)")
    ours.add_argument("--agents", type=positive_int, help="N per world (default: the scenario's)")
    ours.add_argument("--worlds", type=positive_int, default=1, help="W (default %(default)s)")
    ours.add_argument("--obs-preset", choices=OBSERVATION_PRESETS, default="default",
                      help="observation preset, also the observation's name (default %(default)s)")
    ours.add_argument("--seed", type=_seed, help="default: the trainer's (UnityEnvironment(seed=...))")
    ours.add_argument("--mask-a0", action="store_true", help="pure RL: a0 is masked out")
    ours.add_argument("--action-mode", choices=ACTION_MODES, default="discrete",
                      help="discrete: one branch of 6 actions; velocity: 2 continuous actions, (vx, vy) "
                           "in the agent's frame, times v0 (default %(default)s)")
    ours.add_argument("--behavior-name", default=DEFAULT_BEHAVIOR_NAME, help="default %(default)s")
    ours.add_argument("--stats", choices=("auto", "on", "off"), default="auto",
                      help="StatsSideChannel messages (success, collision, timeout rates, EDP): "
                           "auto = only to mlagents-learn (default %(default)s)")
    ours.add_argument("--host", default="localhost", help="the trainer's host (default %(default)s)")
    ours.add_argument("--connect-timeout", type=_seconds, default=300.0,
                      help="seconds to wait for the trainer to listen, 0 = for ever (default %(default)s)")
    return p


def _configure_logging(log_file: str | None) -> None:
    if log_file is None:
        handler: logging.Handler = logging.StreamHandler(sys.stderr)
    elif log_file == "-":
        handler = logging.StreamHandler(sys.stdout)
    else:
        handler = logging.FileHandler(log_file, encoding="utf-8")
    handler.setFormatter(logging.Formatter(LOG_FORMAT))
    logging.basicConfig(level=logging.INFO, handlers=[handler], force=True)


def _package_version() -> str:
    try:
        return f"swarmnav-{metadata.version('swarmnav')}"
    except metadata.PackageNotFoundError:
        return "swarmnav"


def main(argv: list[str] | None = None) -> int:
    args, ignored = parser().parse_known_args(argv)
    _configure_logging(args.log_file)
    if ignored:
        LOG.info("ignored arguments: %s", " ".join(ignored))
    try:
        config = WorldConfig(observation=args.obs_preset, mask_a0=args.mask_a0, action_mode=args.action_mode)
        scenario = resolve_scenario(args.scenario)
        settings = EnvSettings(scenario, args.agents, args.worlds, args.seed or 0, config)
    except (OSError, ScenarioError, ConfigError) as exc:
        LOG.error("%s", exc)
        return 1
    player = Player(
        settings, seed_given=args.seed is not None, behavior_name=args.behavior_name,
        package_version=_package_version(), send_stats={"auto": None, "on": True, "off": False}[args.stats],
    )  # fmt: skip
    communicator = Communicator(args.mlagents_port, args.host)

    received: list[int] = []

    def stop(signum: int, _frame: object) -> None:  # flags only: it may run inside any call
        received.append(signum)
        communicator.interrupt()

    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, stop)
    try:
        player.check()  # compiles the kernels before the trainer's clock runs
        LOG.info("dialing the trainer at %s: %s", communicator.target, settings.describe())
        if communicator.connect(args.connect_timeout or None):
            player.serve(communicator)
    except (PlayerError, CommunicatorError) as exc:
        LOG.error("%s", exc)
        return 1
    finally:
        communicator.close()
    if received:
        LOG.info("%s received, stopped", signal.Signals(received[0]).name)
    LOG.info("closed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
