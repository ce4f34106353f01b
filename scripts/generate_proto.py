"""Regenerate the Python stubs of both contracts.

Usage: python scripts/generate_proto.py [--check]

- ``proto/swarmnav/v1/*.proto`` (our contract) into ``clients/python/swarmnav/v1/``;
- ``proto/mlagents/communicator_objects/*.proto`` (Unity ML-Agents' messages, mirrored)
  into ``server/swarmnav_server/mlagents/proto/``. Those files import each other as
  ``communicator_objects/...`` (Unity's package layout), so protoc writes
  ``from communicator_objects import ...``; the script points those imports at the
  server package instead.

The stubs are committed and never edited by hand. ``--check`` regenerates into a
temporary folder and exits 1 when the committed files differ (the test suite runs it).
"""

from __future__ import annotations

import argparse
import filecmp
import re
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from grpc_tools import protoc

ROOT = Path(__file__).resolve().parent.parent
PROTO_ROOT = ROOT / "proto"


@dataclass(frozen=True)
class StubSet:
    """One contract: its .proto files, where protoc puts the stubs, where they are committed."""

    proto_root: Path  # the -I root the files' imports are relative to
    pattern: str  # the .proto files, relative to proto_root
    generated_dir: str  # where protoc writes them, relative to its output root
    stub_dir: Path  # the committed copy
    init_text: str
    import_from: str | None = None  # `from X import` lines to rewrite ...
    import_to: str | None = None  # ... into `from Y import`


STUB_SETS = (
    StubSet(
        proto_root=PROTO_ROOT,
        pattern="swarmnav/v1/*.proto",
        generated_dir="swarmnav/v1",
        stub_dir=ROOT / "clients" / "python" / "swarmnav" / "v1",
        init_text='"""Generated gRPC stubs of the swarmnav.v1 contract (scripts/generate_proto.py)."""\n',
    ),
    StubSet(
        proto_root=PROTO_ROOT / "mlagents",
        pattern="communicator_objects/*.proto",
        generated_dir="communicator_objects",
        stub_dir=ROOT / "server" / "swarmnav_server" / "mlagents" / "proto",
        init_text=(
            '"""Generated stubs of Unity ML-Agents\' communicator_objects, mirrored in proto/mlagents/ '
            '(scripts/generate_proto.py)."""\n'
        ),
        import_from="communicator_objects",
        import_to="swarmnav_server.mlagents.proto",
    ),
)


def generate(stubs: StubSet, out_root: Path) -> Path:
    """Write ``stubs`` under ``out_root`` and return the folder that holds them."""
    out_root.mkdir(parents=True, exist_ok=True)
    protos = sorted(str(p.relative_to(stubs.proto_root)) for p in stubs.proto_root.glob(stubs.pattern))
    include = Path(protoc.__file__).parent / "_proto"
    args = [
        "grpc_tools.protoc",
        f"-I{stubs.proto_root}",
        f"-I{include}",
        f"--python_out={out_root}",
        f"--pyi_out={out_root}",
        f"--grpc_python_out={out_root}",
        *protos,
    ]
    if protoc.main(args) != 0:
        raise SystemExit(f"protoc failed on {stubs.proto_root.relative_to(ROOT)}")
    stub_dir = out_root / stubs.generated_dir
    if stubs.import_from is not None:
        pattern = re.compile(rf"^from {re.escape(stubs.import_from)} import ", re.MULTILINE)
        for path in sorted(stub_dir.glob("*.py*")):
            path.write_text(pattern.sub(f"from {stubs.import_to} import ", path.read_text()))
    (stub_dir / "__init__.py").write_text(stubs.init_text)
    return stub_dir


def stale_files(generated: Path, stub_dir: Path) -> list[str]:
    names = sorted({p.name for p in generated.iterdir()} | {p.name for p in stub_dir.glob("*")})
    return [
        n for n in names
        if n != "__pycache__"
        and not (
            (generated / n).is_file()
            and (stub_dir / n).is_file()
            and filecmp.cmp(generated / n, stub_dir / n, shallow=False)
        )
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fail if the committed stubs are stale")
    args = parser.parse_args()
    stale_sets = []
    for index, stubs in enumerate(STUB_SETS):
        with tempfile.TemporaryDirectory() as tmp:
            generated = generate(stubs, Path(tmp) / str(index))
            stale = stale_files(generated, stubs.stub_dir)
            where = stubs.stub_dir.relative_to(ROOT)
            if args.check:
                if stale:
                    stale_sets.append(f"{where}: {', '.join(stale)}")
                continue
            shutil.rmtree(stubs.stub_dir, ignore_errors=True)
            shutil.copytree(generated, stubs.stub_dir)
            print(f"wrote {where}")
    if args.check:
        if stale_sets:
            print(f"stale stubs: {'; '.join(stale_sets)}; run python scripts/generate_proto.py")
            return 1
        print("stubs up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
