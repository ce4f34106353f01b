"""Running ``clients/node/examples/navigate.js`` with the real Node.js runtime."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
NODE_CLIENT = REPO / "clients" / "node"
NAVIGATE_JS = NODE_CLIENT / "examples" / "navigate.js"


def node_command(*args: str) -> list[str]:
    """``node examples/navigate.js ARGS``; fails clearly when Node or its deps are missing."""
    node = shutil.which("node")
    assert node, "Node.js is not on PATH (the Node.js client needs Node 20 or later)"
    assert (NODE_CLIENT / "node_modules" / "@grpc" / "grpc-js").is_dir(), (
        "clients/node has no node_modules: run `make install` (npm ci in clients/node)"
    )
    return [node, str(NAVIGATE_JS), *args]


def start_node_example(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(node_command(*args), cwd=NODE_CLIENT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
