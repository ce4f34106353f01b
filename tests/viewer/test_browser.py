"""The viewer page in a real browser: Debian's chromium, headless, driven by playwright-core
(tests/viewer/browser_check.mjs) against a real server whose session a thread steps.

`make test` installs both (apt-get chromium; npm ci at the root for playwright-core).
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


def browser_check(options: dict) -> dict:
    node = shutil.which("node")
    playwright = ROOT / "node_modules" / "playwright-core"
    if node is None or not Path(CHROMIUM).exists() or not playwright.is_dir():
        pytest.skip("needs node, chromium and playwright-core (make test installs them)")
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
