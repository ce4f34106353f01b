"""The viewer over HTTP against a real server with sessions stepped over gRPC: the page,
the session list, the event stream, tokens, and the command line."""

from __future__ import annotations

import base64
import json
import queue
import secrets
import threading
import time

import numpy as np
import pytest
from server_command import server_command
from swarmnav import Client
from swarmnav_server.service.auth import Tokens
from viewer_helpers import DEADLINE_S, EventStream, request, sessions, stepping, wait_for

pytestmark = pytest.mark.timeout(120)

TOKEN_A = secrets.token_urlsafe(32)
TOKEN_B = secrets.token_urlsafe(32)


@pytest.fixture
def viewer_server(make_server):
    return make_server(viewer_port=0)


@pytest.fixture
def secured_server(make_server):
    return make_server(viewer_port=0, tokens=Tokens([TOKEN_A, TOKEN_B], "test tokens"))


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def test_the_page_and_its_files_are_served_with_a_strict_policy(viewer_server):
    url = viewer_server.viewer.url
    status, headers, body = request(url, "/")
    assert status == 200 and headers["content-type"].startswith("text/html")
    assert b'<canvas id="arena"' in body and b'src="viewer.js"' in body
    assert "default-src 'self'" in headers["content-security-policy"]
    assert headers["x-content-type-options"] == "nosniff"
    for path, kind in (("/viewer.js", "text/javascript"), ("/style.css", "text/css")):
        status, headers, body = request(url, path)
        assert status == 200 and headers["content-type"].startswith(kind) and body
    assert request(url, "/nothing-here")[0] == 404
    assert request(url, "/favicon.ico")[0] == 204
    assert request(url, "/api/login", method="PUT")[0] == 501  # read-only: no other methods


def test_the_list_shows_sessions_under_aliases_never_their_ids(viewer_server):
    url = viewer_server.viewer.url
    assert sessions(url) == []
    with stepping(viewer_server.address, "four_wall", agents=30, worlds=2) as stepper:
        wait_for(lambda: stepper.steps > 3, what="steps")
        status, _, body = request(url, "/api/sessions")
        (row,) = json.loads(body)["sessions"]
        session_id = stepper.client._session_id
        assert session_id and session_id not in body.decode() and row["id"] != session_id
        assert (row["scenario"], row["worlds"], row["agents"]) == ("four_wall", 2, 30)
        assert row["step"] > 0 and row["viewers"] == 0


def test_the_stream_sends_the_scene_then_frames_of_the_chosen_world(viewer_server):
    url = viewer_server.viewer.url
    with stepping(viewer_server.address, "random_obstacle", agents=10, worlds=2) as stepper:
        (row,) = sessions(url)
        with EventStream(url, f"/api/stream?session={row['id']}&world=1&agent=3&fps=30") as stream:
            assert stream.status == 200
            assert stream.response.getheader("Content-Type") == "text/event-stream"
            name, scene = stream.next()
            assert name == "scene" and scene["world"] == 1 and scene["worlds"] == 2
            assert scene["agents"] == 10 and scene["rayCount"] == 45 and len(scene["obstacles"]) > 0
            assert len(base64.b64decode(scene["triangles"])) % 24 == 0
            frames = [stream.until("frame") for _ in range(6)]
            steps = [f["step"] for f in frames]
            assert steps == sorted(steps) and steps[-1] > steps[0]
            last = frames[-1]
            assert last["world"] == 1 and last["n"] == 10
            assert len(np.frombuffer(base64.b64decode(last["pos"]), "<f4")) == 20
            assert len(last["rays"]["dist"]) == 45 and last["rays"]["agent"] == 3
            assert last["total"]["trials"] >= last["tally"]["trials"] >= 0
            assert sessions(url)[0]["viewers"] == 1
        session = viewer_server.sessions.open_sessions()[0]
        wait_for(lambda: session.observer is None, what="the feed to detach once the viewer left")
        assert stepper.steps > 0


def test_a_reset_of_a_watched_session_sends_its_new_scene(viewer_server):
    client = Client(viewer_server.address, timeout=DEADLINE_S)
    client.reset("basic", agent_count=5, seed=2)
    try:
        (row,) = sessions(viewer_server.viewer.url)
        with EventStream(viewer_server.viewer.url, f"/api/stream?session={row['id']}") as stream:
            first = stream.until("scene")
            stream.until("frame")
            client.reset("four_wall", agent_count=30, seed=3)
            client.step()
            second = stream.until("scene")
            assert (first["scenario"], second["scenario"]) == ("basic", "four_wall")
            assert second["epoch"] == first["epoch"] + 1 and len(second["obstacles"]) == 4
            frame = stream.until("frame")
            assert frame["epoch"] == second["epoch"] and frame["n"] == 30
    finally:
        client.close()


def test_an_idle_session_gets_a_frame_at_once(viewer_server):
    client = Client(viewer_server.address, timeout=DEADLINE_S)
    client.reset("basic", agent_count=5, seed=2)
    try:
        (row,) = sessions(viewer_server.viewer.url)
        with EventStream(viewer_server.viewer.url, f"/api/stream?session={row['id']}") as stream:
            assert stream.next()[0] == "scene"
            frame = stream.until("frame")
            assert frame["step"] == 0 and frame["rays"] is None
            assert set(np.frombuffer(base64.b64decode(frame["act"]), "i1")) == {-1}  # no step yet
    finally:
        client.close()


def test_bad_stream_requests_are_refused(viewer_server):
    url = viewer_server.viewer.url
    with stepping(viewer_server.address, agents=4) as _:
        (row,) = sessions(url)
        assert request(url, "/api/stream?session=nope")[0] == 404
        assert request(url, f"/api/stream?session={row['id']}&world=1")[0] == 400
        assert request(url, f"/api/stream?session={row['id']}&world=x")[0] == 400


def test_a_closed_session_ends_its_stream_with_gone(viewer_server):
    url = viewer_server.viewer.url
    client = Client(viewer_server.address, timeout=DEADLINE_S)
    client.reset("basic", agent_count=4, seed=1)
    (row,) = sessions(url)
    with EventStream(url, f"/api/stream?session={row['id']}") as stream:
        stream.until("frame")
        client.close()
        assert stream.until("gone")["reason"]
    assert sessions(url) == []


def test_stopping_the_server_ends_open_streams(make_server):
    server = make_server(viewer_port=0)
    with stepping(server.address, agents=4):
        (row,) = sessions(server.viewer.url)
        stream = EventStream(server.viewer.url, f"/api/stream?session={row['id']}")
        stream.until("frame")
        started = time.monotonic()
        server.viewer.stop()
        while stream.response.readline():
            assert time.monotonic() - started < DEADLINE_S
        stream.close()


# ----------------------------------------------------------------- tokens


def test_with_tokens_every_api_call_needs_one(secured_server):
    url = secured_server.viewer.url
    with stepping(secured_server.address, agents=4, token=TOKEN_A) as stepper:
        for path in ("/api/sessions", "/api/stream?session=x"):
            status, _, body = request(url, path)
            assert status == 401 and b"token" in body
            assert request(url, path, headers=bearer(secrets.token_urlsafe(32)))[0] == 401
            assert request(url, path, headers={"Authorization": "Basic abc"})[0] == 401
        (row,) = sessions(url, bearer(TOKEN_A))
        assert stepper.client._session_id not in json.dumps(row)
        with EventStream(url, f"/api/stream?session={row['id']}", bearer(TOKEN_A)) as stream:
            assert stream.status == 200 and stream.next()[0] == "scene"
        assert request(url, "/")[0] == 200  # the page itself holds no data


def test_each_token_sees_only_its_own_sessions(secured_server):
    url = secured_server.viewer.url
    with stepping(secured_server.address, agents=4, token=TOKEN_A):
        (row,) = sessions(url, bearer(TOKEN_A))
        assert sessions(url, bearer(TOKEN_B)) == []
        assert request(url, f"/api/stream?session={row['id']}", headers=bearer(TOKEN_B))[0] == 404


def test_a_token_in_the_address_logs_in_with_a_cookie_and_leaves_the_address(secured_server):
    url = secured_server.viewer.url
    status, headers, _ = request(url, f"/?world=1&token={TOKEN_A}")
    assert status == 303 and headers["location"] == "/?world=1"
    cookie = headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie and TOKEN_A not in cookie
    value = cookie.split(";", 1)[0]
    with stepping(secured_server.address, agents=4, token=TOKEN_A):
        (row,) = sessions(url, {"Cookie": value})
        with EventStream(url, f"/api/stream?session={row['id']}", {"Cookie": value}) as stream:
            assert stream.next()[0] == "scene"
    assert request(url, "/api/sessions", headers={"Cookie": "swarmnav_viewer=forged"})[0] == 401
    status, headers, _ = request(url, f"/?token={secrets.token_urlsafe(32)}")
    assert status == 401 and "set-cookie" not in headers


def test_the_login_form_posts_the_token(secured_server):
    url = secured_server.viewer.url
    form = {"Content-Type": "application/x-www-form-urlencoded"}
    body = f"token={TOKEN_B}".encode()
    status, headers, _ = request(url, "/api/login", method="POST", headers=form, body=body)
    assert status == 204
    cookie = headers["set-cookie"].split(";", 1)[0]
    assert request(url, "/api/sessions", headers={"Cookie": cookie})[0] == 200
    wrong = f"token={secrets.token_urlsafe(32)}".encode()
    assert request(url, "/api/login", method="POST", headers=form, body=wrong)[0] == 401


# ----------------------------------------------------------------- command line


def test_the_command_serves_the_viewer_and_prints_its_address(start_server_process):
    handle = start_server_process("--viewer-port", "0")
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: lines.put(handle.process.stdout.readline()), daemon=True).start()
    line = lines.get(timeout=DEADLINE_S)
    assert line.startswith("swarmnav-server viewer on http://127.0.0.1:"), line
    url = line.split(" on ", 1)[1].strip()
    assert request(url, "/")[0] == 200 and sessions(url) == []
    with stepping(handle.address, agents=4):
        assert len(sessions(url)) == 1


def test_the_command_refuses_a_viewer_port_that_is_taken(start_server_process, tmp_path):
    import subprocess

    first = start_server_process("--viewer-port", "0")
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: lines.put(first.process.stdout.readline()), daemon=True).start()
    port = lines.get(timeout=DEADLINE_S).rsplit(":", 1)[1].strip("/\n")
    done = subprocess.run(
        [*server_command(), "--host", "127.0.0.1", "--port", "0", "--viewer-port", port],
        capture_output=True, text=True, timeout=DEADLINE_S * 3,
    )  # fmt: skip
    assert done.returncode == 1 and "viewer: cannot bind" in done.stderr


def test_with_the_servers_certificate_the_viewer_speaks_https(make_server, tmp_path):
    import http.client
    import ssl

    from tls_certs import make_pki

    pki = make_pki(tmp_path)
    server = make_server(
        viewer_port=0, tls_cert=str(pki.cert), tls_key=str(pki.key), tokens=Tokens([TOKEN_A], "test")
    )
    url = server.viewer.url
    assert url.startswith("https://127.0.0.1:")
    context = ssl.create_default_context(cafile=str(pki.ca))
    connection = http.client.HTTPSConnection("127.0.0.1", server.viewer.port, context=context, timeout=10)
    try:
        connection.request("GET", f"/?token={TOKEN_A}")
        response = connection.getresponse()
        response.read()
        assert response.status == 303 and "; Secure" in response.getheader("Set-Cookie")
    finally:
        connection.close()
    try:  # plaintext gets no answer
        status = request(url.replace("https", "http", 1), "/api/sessions")[0]
    except (OSError, http.client.HTTPException):
        status = None
    assert status is None
