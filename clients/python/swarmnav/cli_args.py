"""argparse value types and flags shared by the server's and the trainer's commands.

They live in the client package because it is the one layer every command may import
(it imports only the standard library, grpc, numpy and its own stubs); each type names
the rule it checks.
"""

from __future__ import annotations

import argparse
import math


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}")
    return value


def positive_float(text: str) -> float:
    value = float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    value = float(text)
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def listen_port(text: str) -> int:
    """A port to bind; 0 = any free port."""
    value = int(text)
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be in [0, 65535], got {text}")
    return value


def dial_port(text: str) -> int:
    """A port to connect to."""
    value = int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be in [1, 65535], got {text}")
    return value


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """``--json``: print one JSON object (strict: see `swarmnav.strict_json`) instead of a report.

    The group every ``swarmnav-bench`` and ``swarmnav-train-bench`` subcommand has.
    """
    group = parser.add_argument_group("output")
    group.add_argument(
        "--json", action="store_true", help="print one JSON object (NaN and infinities as null)"
    )
