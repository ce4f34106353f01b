"""`swarmnav-export`: copy a training checkpoint without its optimiser state (a small file
that `swarmnav-eval --checkpoint` reads but `swarmnav-train --resume` does not)."""

from __future__ import annotations

import argparse
import sys

from ..checkpoint import export_policy


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="swarmnav-export", description=__doc__)
    p.add_argument("checkpoint", help="a swarmnav-train checkpoint.pt")
    p.add_argument("target", help="where to write the policy")
    args = p.parse_args(argv)
    try:
        export_policy(args.checkpoint, args.target)
    except ValueError as error:
        print(f"swarmnav-export: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
