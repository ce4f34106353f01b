"""`swarmnav-export`: copy a training checkpoint without its optimiser state (a small file
that `swarmnav-eval --checkpoint` reads but `swarmnav-train --resume` does not)."""

from __future__ import annotations

import argparse
import sys

from .extra import needs_trainer_extra


@needs_trainer_extra("swarmnav-export")
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="swarmnav-export", description=__doc__)
    p.add_argument("checkpoint", help="a swarmnav-train checkpoint.pt")
    p.add_argument("target", help="where to write the policy")
    args = p.parse_args(argv)
    from ..checkpoint import export_policy  # torch: the trainer extra (--help works without it)

    try:
        export_policy(args.checkpoint, args.target)
    except ValueError as error:
        print(f"swarmnav-export: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
