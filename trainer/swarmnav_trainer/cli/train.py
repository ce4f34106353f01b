"""`swarmnav-train`: learn one shared policy with PPO against swarmnav servers over gRPC.

Servers that require a token: --token-file PATH (else env SWARMNAV_TOKEN_FILE, else env
SWARMNAV_TOKEN); servers that speak TLS: --tls-ca PATH. Neither is written to the run's
config.yaml or checkpoints.
"""

from __future__ import annotations

import argparse
import os
import shlex
import signal
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from swarmnav import SwarmnavError
from swarmnav.credentials import CredentialsError, read_pem, resolve_client_token

from ..addresses import AddressError, expand_addresses
from ..config import ConfigError, add_override_arguments, load_config, overrides_from_args
from ..config_reference import PrintReference
from .extra import needs_trainer_extra

if TYPE_CHECKING:
    from ..train import TrainResult


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-train", description=__doc__)
    p.add_argument("--config", help="YAML config (default: the paper's Table 1 defaults)")
    p.add_argument(
        "--config-reference",
        action=PrintReference,
        help="print every config key with its default and doc (Markdown)",
    )
    p.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="HOST:PORT",
        help="a server to collect from; repeat for several; dns:///NAME:PORT = every address "
        "NAME resolves to (e.g. the replicas of a scaled compose service); none = start a local server",
    )
    p.add_argument(
        "--run-dir", help="where checkpoints, logs and the resolved config go (default runs/NAME-TIME)"
    )
    p.add_argument("--resume", action="store_true", help="continue the run in --run-dir from its checkpoint")
    p.add_argument("--force", action="store_true", help="start over in a --run-dir that holds a run")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar: a plain line every 10 updates instead (for logs)")
    p.add_argument(
        "--token-file",
        metavar="PATH",
        help="the --env servers' token, one line (default: env SWARMNAV_TOKEN_FILE, else env "
        "SWARMNAV_TOKEN, else none); never written to the run",
    )
    p.add_argument("--tls-ca", metavar="PATH", help="talk TLS to the --env servers, trusting this PEM CA")
    p.add_argument(
        "--tls-server-name",
        metavar="NAME",
        help="with --tls-ca: the name the servers' certificates hold, when not the --env host",
    )
    add_override_arguments(p)
    return p


def client_settings(args: argparse.Namespace) -> dict:
    """The `Client` arguments for --env servers, checked now (before anything is written).

    Raises:
        CredentialsError: an unreadable or malformed token file or CA file.
    """
    if args.tls_server_name is not None and args.tls_ca is None:
        raise CredentialsError("--tls-server-name: needs --tls-ca")
    settings: dict = {}
    if args.token_file is not None:
        resolve_client_token(token_file=args.token_file)
        settings["token_file"] = args.token_file
    else:
        resolve_client_token()  # env SWARMNAV_TOKEN_FILE / SWARMNAV_TOKEN, which Client reads too
    if args.tls_ca is not None:
        read_pem(args.tls_ca, "--tls-ca", "CERTIFICATE")
        settings["tls_ca"] = args.tls_ca
        settings["tls_server_name"] = args.tls_server_name
    return settings


#: Set by `make train`: the command that resumes its run, printed instead of swarmnav-train's own.
RESUME_COMMAND_ENV = "SWARMNAV_RESUME_COMMAND"


class _StopOnSignal:
    """SIGTERM / SIGINT / SIGHUP: the first ends the run after the update in progress
    (with a checkpoint, the sessions and the local server closed; the trainer then exits
    0); a second exits at once with 128 + the signal, losing the updates since the last
    checkpoint. SIGHUP is left alone where it is ignored (``nohup``).

    The handler only sets a flag and writes one line with ``os.write`` (no buffered print,
    which a signal may interrupt): raising inside gRPC's or threading's code could leave
    a lock held and the shutdown waiting on it.
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self.signals = [signal.SIGTERM, signal.SIGINT]
        if signal.getsignal(signal.SIGHUP) is not signal.SIG_IGN:
            self.signals.append(signal.SIGHUP)

    def __call__(self, signum: int, frame: object) -> None:
        if self.received is not None:
            raise SystemExit(128 + signum)
        self.received = signum
        name = signal.Signals(signum).name
        message = (
            f"\nswarmnav-train: {name}: stopping after the update in progress, with a checkpoint "
            "(a second Ctrl-C or signal aborts at once, losing the updates since the last checkpoint)\n"
        )
        os.write(sys.stderr.fileno(), message.encode())

    def requested(self) -> bool:
        return self.received is not None


@needs_trainer_extra("swarmnav-train")
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    stop = _StopOnSignal()
    if threading.current_thread() is not threading.main_thread():
        return run(args, stop)
    previous = {signum: signal.signal(signum, stop) for signum in stop.signals}
    try:
        return run(args, stop)  # a clean stop is a success: the run continues with --resume
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def resume_command(args: argparse.Namespace, run_dir: str) -> str:
    """The command that continues this run: `make train`'s (from its environment) or
    swarmnav-train's, with the servers and credentials flags it was given (the config and
    its overrides are in the checkpoint)."""
    made = os.environ.get(RESUME_COMMAND_ENV)
    if made:
        return made
    argv = ["swarmnav-train", "--run-dir", run_dir, "--resume"]
    argv += [part for address in args.env for part in ("--env", address)]
    for flag, value in (("--token-file", args.token_file), ("--tls-ca", args.tls_ca),
                        ("--tls-server-name", args.tls_server_name)):  # fmt: skip
        if value is not None:
            argv += [flag, value]
    if args.no_progress:
        argv.append("--no-progress")
    return shlex.join(argv)


def summary(result: TrainResult) -> str:
    """The last line: the whole run's totals and training time, then this session's if
    the run was resumed (training time: from a session's first update to its last)."""
    from ..reporting import clock

    totals = f"{result.updates} updates, {result.agent_steps:,} agent-steps"
    line = f"swarmnav-train: {totals} in {clock(result.seconds)}"
    if result.session_updates != result.updates:
        line += f" (this session: {result.session_updates} updates in {clock(result.session_seconds)})"
    return f"{line}; checkpoint {result.checkpoint}"


def run(args: argparse.Namespace, stop: _StopOnSignal) -> int:
    # torch comes with the trainer extra: imported here, so --help works without it
    from ..checkpoint import read_checkpoint
    from ..train import BEST_NAME, CHECKPOINT_NAME, train

    overrides = overrides_from_args(args)
    try:
        if args.resume:
            if not args.run_dir:
                raise ConfigError("--resume: needs --run-dir of the run to continue")
            payload = read_checkpoint(Path(args.run_dir) / CHECKPOINT_NAME)
            config = load_config(args.config, overrides, base=payload["config"])
        else:
            config = load_config(args.config, overrides)
    except ValueError as error:
        print(f"swarmnav-train: {error}", file=sys.stderr)
        return 2
    name = f"{Path(args.config).stem if args.config else 'default'}-{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir = args.run_dir or str(Path("runs") / name)
    if not args.resume and not args.force and (Path(run_dir) / CHECKPOINT_NAME).exists():
        print(
            f"swarmnav-train: {run_dir} holds a run: --resume continues it, --force starts over",
            file=sys.stderr,
        )
        return 2
    try:
        addresses = expand_addresses(args.env)
    except AddressError as error:
        print(f"swarmnav-train: {error}", file=sys.stderr)
        return 2
    try:
        settings = client_settings(args)
    except CredentialsError as error:
        print(f"swarmnav-train: {error}", file=sys.stderr)
        return 2
    if addresses:
        servers = ", ".join(addresses)
        print(f"swarmnav-train: collecting from {len(addresses)} server(s): {servers}", flush=True)
    try:
        result = train(
            config,
            run_dir,
            addresses,
            resume=args.resume,
            progress="lines" if args.no_progress else True,
            should_stop=stop.requested,
            client_settings=settings,
        )
    except ConfigError as error:  # a validation scenario that does not load
        print(f"swarmnav-train: {error}", file=sys.stderr)
        return 2
    except (SwarmnavError, ValueError) as error:  # a server refused a request, or a bad checkpoint
        print(f"swarmnav-train: {error}", file=sys.stderr)
        return 1
    print(summary(result), flush=True)
    if not result.finished:
        best = Path(run_dir) / BEST_NAME
        kept = f"best.pt {best}" if best.exists() else "no best.pt yet"
        resume = resume_command(args, run_dir)
        print(f"swarmnav-train: stopped before run.total_steps ({kept}); resume: {resume}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
