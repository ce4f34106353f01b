"""The viewer page in a real browser: Debian's chromium, headless, driven by playwright-core
(tests/viewer/browser_check.mjs) against a real server whose session a thread steps.

`make test` installs both (apt-get chromium where it can; npm ci at the root for playwright-core);
without them the tests skip, saying what is missing and how to install it (under CI=true they fail).
To refresh docs/viewer.md's screenshot: SWARMNAV_VIEWER_SCREENSHOT=docs/figures/viewer.png.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import subprocess
from pathlib import Path

import pytest
from swarmnav_server.service.auth import Tokens
from viewer_helpers import stepping

pytestmark = pytest.mark.timeout(120)
ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(__file__).with_name("browser_check.mjs")
CHROMIUM = os.environ.get("SWARMNAV_CHROMIUM", "/usr/bin/chromium")
BROWSER_TIMEOUT_S = 90
INSTALL_CHROMIUM = "sudo apt-get update && sudo apt-get install -y --no-install-recommends chromium"


def missing_tools() -> list[str]:
    """What this machine lacks to run the browser check, each with the command that installs it."""
    missing = []
    if shutil.which("node") is None:
        missing.append("node (Node.js 20 or later) is not on PATH")
    if not Path(CHROMIUM).exists():
        missing.append(f"{CHROMIUM} is missing: run `{INSTALL_CHROMIUM}` (or set SWARMNAV_CHROMIUM)")
    if not (ROOT / "node_modules" / "playwright-core").is_dir():
        missing.append("node_modules/playwright-core is missing: run `make install` (npm ci)")
    return missing


@pytest.fixture(autouse=True)
def browser_tools() -> None:
    """Skip, loudly, before any server starts where a tool is missing; fail instead under CI=true."""
    missing = missing_tools()
    if missing:
        reason = "BROWSER TEST NOT RUN: " + "; ".join(missing)
        if os.environ.get("CI") == "true":  # CI must run every test
            pytest.fail(f"CI=true: {reason}", pytrace=False)
        pytest.skip(reason)


def browser_check(options: dict) -> dict:
    node = shutil.which("node")
    assert node is not None
    done = subprocess.run(
        [node, str(SCRIPT), json.dumps({**options, "chromium": CHROMIUM})],
        capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S, cwd=ROOT,
    )  # fmt: skip
    assert done.returncode == 0, f"{done.stderr}\n{done.stdout}"
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_page_draws_a_live_session_toggles_layers_and_shows_an_agents_rays(make_server, tmp_path):
    server = make_server(viewer_port=0)
    shot = tmp_path / "viewer.png"
    with stepping(server.address, "random_obstacle", agents=60, worlds=2, seed=4, pause=0.003):
        seen = browser_check({"url": server.viewer.url, "screenshot": str(shot), "world": 1, "agent": 5})
    assert seen["agentsDrawn"] == 60 and seen["world"] == 1 and seen["agentPixels"] > 20
    assert seen["stepsMoved"] > 10 and seen["rate"] > 0
    assert seen["trianglesDrawn"] > 100  # random rectangles: a real mesh
    assert seen["selected"] >= 0 and seen["raysDrawn"] == 45
    assert shot.stat().st_size > 10_000 and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    target = os.environ.get("SWARMNAV_VIEWER_SCREENSHOT")
    if target:
        shutil.copyfile(shot, ROOT / target)


def test_a_secured_viewer_logs_in_with_the_token_in_the_address(make_server):
    token = secrets.token_urlsafe(32)
    server = make_server(viewer_port=0, tokens=Tokens([token], "test token"))
    with stepping(server.address, "circle_transport", agents=20, token=token, pause=0.003):
        seen = browser_check({"url": server.viewer.url, "token": token, "agent": 0})
    assert "token" not in seen["url"] and seen["agentsDrawn"] == 20 and seen["raysDrawn"] == 45
