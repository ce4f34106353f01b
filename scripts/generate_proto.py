"""Regenerate the Python stubs of proto/swarmnav/v1/*.proto into clients/python/swarmnav/v1/.

Usage: python scripts/generate_proto.py [--check]

The stubs are committed and never edited by hand. ``--check`` regenerates into a
temporary folder and exits 1 when the committed files differ (the test suite runs it).
"""

from __future__ import annotations

import argparse
import filecmp
import shutil
import sys
import tempfile
from pathlib import Path

from grpc_tools import protoc

ROOT = Path(__file__).resolve().parent.parent
PROTO_ROOT = ROOT / "proto"
PACKAGE_ROOT = ROOT / "clients" / "python"
STUB_DIR = PACKAGE_ROOT / "swarmnav" / "v1"
INIT_TEXT = '"""Generated gRPC stubs of the swarmnav.v1 contract (scripts/generate_proto.py)."""\n'


def generate(out_root: Path) -> Path:
    """Write the stubs under ``out_root``/swarmnav/v1 and return that folder."""
    protos = sorted(str(p.relative_to(PROTO_ROOT)) for p in PROTO_ROOT.glob("swarmnav/v1/*.proto"))
    include = Path(protoc.__file__).parent / "_proto"
    args = [
        "grpc_tools.protoc",
        f"-I{PROTO_ROOT}",
        f"-I{include}",
        f"--python_out={out_root}",
        f"--pyi_out={out_root}",
        f"--grpc_python_out={out_root}",
        *protos,
    ]
    if protoc.main(args) != 0:
        raise SystemExit("protoc failed")
    stub_dir = out_root / "swarmnav" / "v1"
    (stub_dir / "__init__.py").write_text(INIT_TEXT)
    return stub_dir


def stale_files(generated: Path) -> list[str]:
    names = sorted({p.name for p in generated.iterdir()} | {p.name for p in STUB_DIR.glob("*")})
    return [
        n for n in names
        if n != "__pycache__"
        and not (
            (generated / n).is_file()
            and (STUB_DIR / n).is_file()
            and filecmp.cmp(generated / n, STUB_DIR / n, shallow=False)
        )
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fail if the committed stubs are stale")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        generated = generate(Path(tmp))
        stale = stale_files(generated)
        if args.check:
            if stale:
                print(f"stale stubs: {', '.join(stale)}; run python scripts/generate_proto.py")
                return 1
            print("stubs up to date")
            return 0
        shutil.rmtree(STUB_DIR, ignore_errors=True)
        shutil.copytree(generated, STUB_DIR)
    print(f"wrote {STUB_DIR.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
