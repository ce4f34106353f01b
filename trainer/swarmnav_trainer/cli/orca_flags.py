"""ORCA's parameters as flags (`swarmnav-eval --policy orca`, `swarmnav-tables --orca`)."""

from __future__ import annotations

import argparse

from swarmnav.cli_args import non_negative_float, positive_float, positive_int
from swarmnav_server.sim.orca import OrcaConfig


def add_orca_arguments(p: argparse.ArgumentParser) -> None:
    """--orca-neighbour-distance, --orca-max-neighbours, --orca-time-horizon,
    --orca-time-horizon-obstacles, --orca-safety-margin, --orca-perturbation, with `OrcaConfig`'s
    defaults (radius r, max speed v0)."""
    defaults = OrcaConfig()
    group = p.add_argument_group("ORCA (the built-in policy orca)")
    group.add_argument("--orca-neighbour-distance", type=positive_float, default=defaults.neighbour_distance,
                       metavar="D", help="centres closer than D are neighbours (default %(default)s)")
    group.add_argument("--orca-max-neighbours", type=positive_int, default=defaults.max_neighbours,
                       metavar="K", help="at most this many, the nearest (default %(default)s)")
    group.add_argument("--orca-time-horizon", type=positive_float, default=defaults.time_horizon,
                       metavar="STEPS", help="avoid agents this many steps ahead (default %(default)s)")
    group.add_argument("--orca-time-horizon-obstacles", type=positive_float,
                       default=defaults.time_horizon_obstacles, metavar="STEPS",
                       help="avoid static edges this many steps ahead (default %(default)s)")
    group.add_argument("--orca-safety-margin", type=non_negative_float, default=defaults.safety_margin,
                       metavar="M", help="keep discs of r + M clear; 0 is the reference library's rule "
                       "(default %(default)s)")
    group.add_argument("--orca-perturbation", type=non_negative_float, default=defaults.perturbation,
                       metavar="P", help="add to each preferred velocity, every step, a vector of length "
                       "up to P (a deterministic draw), which breaks symmetric deadlocks; 0: none "
                       "(default %(default)s)")  # fmt: skip


def orca_config(args: argparse.Namespace) -> OrcaConfig:
    """The `OrcaConfig` of the parsed flags."""
    return OrcaConfig(
        neighbour_distance=args.orca_neighbour_distance,
        max_neighbours=args.orca_max_neighbours,
        time_horizon=args.orca_time_horizon,
        time_horizon_obstacles=args.orca_time_horizon_obstacles,
        safety_margin=args.orca_safety_margin,
        perturbation=args.orca_perturbation,
    )
