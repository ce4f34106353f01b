"""The test-protocol flags `swarmnav-eval` and `swarmnav-tables` share."""

from __future__ import annotations

import argparse

from swarmnav.cli_args import non_negative_float, positive_int


def add_protocol_arguments(p: argparse.ArgumentParser, trials: int, max_steps: int) -> None:
    """--trials, --max-steps, --seed; how checkpoints act (--temperature / --sample); the
    world's safety masks (--mask-blocked-moves, --mask-contact-moves)."""
    group = p.add_argument_group("test protocol")
    group.add_argument("--trials", type=positive_int, default=trials,
                       help="trials per N (default %(default)s)")
    group.add_argument("--max-steps", type=positive_int, default=max_steps,
                       help="give up after this many steps (default %(default)s)")
    group.add_argument("--seed", type=int, default=0)
    acting = group.add_mutually_exclusive_group()
    acting.add_argument("--temperature", type=non_negative_float, default=0.0, metavar="T",
                        help="checkpoint actions: 0 = the most probable (default); T > 0 samples "
                        "softmax(logits / T)")
    acting.add_argument("--sample", action="store_const", const=1.0, dest="temperature",
                        help="sample the trained distribution (= --temperature 1)")
    group.add_argument("--mask-blocked-moves", action="store_true",
                       help="mask a2 / a5 where they would hit a static obstacle (the world option "
                       "mask_blocked_moves), on top of each policy's world config")
    group.add_argument("--mask-contact-moves", action="store_true",
                       help="mask a0 / a2 / a5 where they could end in contact with another agent "
                       "(the world option mask_contact_moves), on top of each policy's world config")
