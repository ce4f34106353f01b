"""The viewer's HTTP side: one page, a session list, and a Server-Sent Events stream per viewer.

Endpoints (all GET but the login):

- ``/`` (``index.html``), ``/viewer.js``, ``/style.css``: the page, plain files shipped
  in the package; they hold no data. ``/?token=T`` logs in (below) and redirects to ``/``.
- ``/api/sessions``: the ready sessions the caller may see, each under an alias (an
  HMAC of its id with a key drawn at start-up): the viewer never shows a session id,
  which is what a gRPC client needs to step or close a session.
- ``/api/stream?session=ALIAS&world=W&agent=K&fps=F``: ``text/event-stream``: a
  ``scene`` event (arena, obstacles, navmesh) at the start and after every reset, then
  ``frame`` events at most F (1..30, default 20) per second, each the newest frame (the
  ones in between are dropped and counted in the frame's ``dropped``), with the rays of
  agent K (-1: none); ``gone`` when the session closes. See `frames` for how frames are
  fed without slowing steps.
- ``POST /api/login`` (form field ``token``): logs in.

Read-only: nothing here changes a session. Authentication mirrors the gRPC server's:
without tokens everything is open (like the gRPC port); with tokens every ``/api/``
request needs ``Authorization: Bearer <token>`` or the cookie a login sets (HttpOnly,
SameSite=Strict, Secure under TLS; a random value mapped to the token's owner, never the
token itself; 12 h), and the caller sees only the sessions of its own token, as over
gRPC. With the server's TLS certificate the viewer speaks HTTPS on its port.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import secrets
import socket
import socketserver
import ssl
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from http import HTTPStatus
from http.cookies import CookieError, SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any
from urllib.parse import parse_qs, unquote, urlencode, urlsplit

from ..sim.kinematics import ACTION_NAMES
from .frames import FrameFeed, Scene, Watch, frame_json, scene_json
from .protocol import SessionSource, TokenCheck, ViewedSession

log = logging.getLogger(__name__)

COOKIE = "swarmnav_viewer"
LOGIN_SECONDS = 12 * 3600
MAX_LOGINS = 256  # the oldest login is forgotten beyond this
MAX_STREAMS = 32  # open event streams at once; more are refused 503
MAX_FPS, DEFAULT_FPS = 30, 20
KEEPALIVE_SECONDS = 15.0
SESSION_CHECK_SECONDS = 1.0
SEND_TIMEOUT_SECONDS = 20.0  # a viewer that takes nothing for this long is dropped
STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/viewer.js": ("viewer.js", "text/javascript; charset=utf-8"),
    "/style.css": ("style.css", "text/css; charset=utf-8"),
}
SECURITY_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'self'"
    ),
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
}


class Feeds:
    """The frame feeds of the sessions being watched, and the session aliases."""

    def __init__(self, store: SessionSource) -> None:
        self.store = store
        self._key = secrets.token_bytes(32)
        self._feeds: dict[str, FrameFeed] = {}
        self._lock = threading.Lock()

    def alias(self, session: ViewedSession) -> str:
        return hmac.new(self._key, session.id.encode(), hashlib.sha256).hexdigest()[:20]

    def visible(self, owner: str) -> list[ViewedSession]:
        """The ready sessions of ``owner`` ("" without authentication)."""
        return [s for s in self.store.open_sessions() if s.owner == owner and s.world is not None]

    def find(self, alias: str, owner: str) -> ViewedSession | None:
        for session in self.visible(owner):
            if hmac.compare_digest(self.alias(session), alias):
                return session
        return None

    def is_open(self, session: ViewedSession) -> bool:
        return any(s is session for s in self.store.open_sessions())

    def watchers(self, session: ViewedSession) -> int:
        feed = self._feeds.get(session.id)
        return len(feed._watches) if feed is not None else 0

    @contextmanager
    def watch(self, session: ViewedSession, world: int, agent: int) -> Iterator[tuple[FrameFeed, Watch]]:
        """Watch ``world`` of ``session``: the first viewer makes the feed its observer."""
        with self._lock:
            feed = self._feeds.setdefault(session.id, FrameFeed())
            handle = feed.watch(world, agent)
            # A frame at once (even of an idle session), copied under the session lock; a
            # long Reset in progress only delays it to the session's next reset or step.
            if session.lock.acquire(timeout=5.0):
                try:
                    if session.observer is not feed:
                        feed.start(session.step_index)
                        session.observer = feed
                    current = session.world
                    if current is not None and feed.latest(world) is None:
                        feed(current, None, None, session.step_index)
                finally:
                    session.lock.release()
            else:
                session.observer = feed
        try:
            yield feed, handle
        finally:
            with self._lock:
                feed.unwatch(handle)
                if not feed.watched:
                    if session.observer is feed:
                        session.observer = None
                    if self._feeds.get(session.id) is feed:
                        del self._feeds[session.id]


class Logins:
    """Cookie values of logged-in browsers → the owner label of the token they gave."""

    def __init__(self) -> None:
        self._owners: OrderedDict[str, tuple[str, float]] = OrderedDict()
        self._lock = threading.Lock()

    def add(self, owner: str) -> str:
        value = secrets.token_urlsafe(32)
        with self._lock:
            self._owners[value] = (owner, time.monotonic() + LOGIN_SECONDS)
            while len(self._owners) > MAX_LOGINS:
                self._owners.popitem(last=False)
        return value

    def owner(self, value: str) -> str | None:
        with self._lock:
            entry = self._owners.get(value)
            if entry is None:
                return None
            if entry[1] < time.monotonic():
                del self._owners[value]
                return None
            return entry[0]


class _HTTPServer(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True
    viewer: ViewerServer

    def server_bind(self) -> None:  # HTTPServer's would look the host's name up (DNS)
        socketserver.TCPServer.server_bind(self)
        self.server_name, self.server_port = str(self.server_address[0]), int(self.server_address[1])

    def finish_request(self, request: Any, client_address: Any) -> None:
        context = self.viewer.tls_context
        if context is not None:  # the handshake runs on the request's own thread
            request.settimeout(SEND_TIMEOUT_SECONDS)
            try:
                request = context.wrap_socket(request, server_side=True)
            except (ssl.SSLError, OSError) as exc:
                log.info("viewer: TLS handshake with %s failed: %s", client_address[0], exc)
                return
        super().finish_request(request, client_address)

    def handle_error(self, request: Any, client_address: Any) -> None:
        log.debug("viewer: request from %s failed", client_address, exc_info=True)


class _HTTPServer6(_HTTPServer):
    address_family = socket.AF_INET6


class ViewerServer:
    """The browser viewer of a server's sessions (a `SessionSource`) on ``host:port`` (0: any free port).

    Args:
        tokens: the gRPC server's tokens; None = open, as the gRPC port is.
        tls_cert, tls_key: serve HTTPS with these (the gRPC server's certificate).
    """

    def __init__(
        self,
        store: SessionSource,
        host: str = "127.0.0.1",
        port: int = 0,
        tokens: TokenCheck | None = None,
        tls_cert: str | None = None,
        tls_key: str | None = None,
    ) -> None:
        self.feeds = Feeds(store)
        self.tokens = tokens
        self.logins = Logins()
        self.tls_context: ssl.SSLContext | None = None
        if tls_cert is not None and tls_key is not None:
            self.tls_context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
            self.tls_context.load_cert_chain(tls_cert, tls_key)
        self.stopping = threading.Event()
        self.streams = threading.BoundedSemaphore(MAX_STREAMS)
        self._host = host
        server_class = _HTTPServer6 if ":" in host else _HTTPServer
        self._httpd = server_class((host.strip("[]"), port), _Handler, bind_and_activate=False)
        self._httpd.viewer = self
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        return int(self._httpd.server_address[1])

    @property
    def url(self) -> str:
        host = f"[{self._host}]" if ":" in self._host else self._host
        return f"{'https' if self.tls_context else 'http'}://{host}:{self.port}/"

    def start(self) -> ViewerServer:
        """Bind and serve in a daemon thread. Raises OSError when the port cannot be bound."""
        try:
            self._httpd.server_bind()
            self._httpd.server_activate()
        except OSError:
            self._httpd.server_close()
            raise
        self._thread = threading.Thread(
            target=self._httpd.serve_forever, kwargs={"poll_interval": 0.2}, name="swarmnav-viewer",
            daemon=True,
        )  # fmt: skip
        self._thread.start()
        log.info("viewer on %s (%s)", self.url, "token required" if self.tokens else "no token")
        return self

    def stop(self) -> None:
        """End every stream and stop serving."""
        self.stopping.set()
        if self._thread is not None:
            self._httpd.shutdown()
            self._thread.join(timeout=5.0)
            self._thread = None
        self._httpd.server_close()


class _Handler(BaseHTTPRequestHandler):
    server: _HTTPServer
    server_version = "swarmnav-viewer"
    sys_version = ""
    timeout = SEND_TIMEOUT_SECONDS

    @property
    def viewer(self) -> ViewerServer:
        return self.server.viewer

    def log_message(self, format: str, *args: Any) -> None:  # never the query: it may hold a token
        log.debug("viewer: %s %s", self.client_address[0], self.command)

    # ------------------------------------------------------------- routing

    def do_GET(self) -> None:  # noqa: N802
        url = urlsplit(self.path)
        query = parse_qs(url.query)
        if url.path in STATIC:
            if "token" in query:
                # Read as typed: a token may hold '+', which a form decoding turns into ' '.
                raw = (unquote(p[6:]) for p in url.query.split("&") if p.startswith("token="))
                token = next(raw, query["token"][0])
                rest = urlencode([(k, v) for k, vs in query.items() if k != "token" for v in vs])
                self._login(token, redirect=url.path + (f"?{rest}" if rest else ""))
            else:
                self._static(*STATIC[url.path])
            return
        if url.path == "/api/sessions":
            owner = self._owner()
            if owner is not None:
                self._sessions(owner)
            return
        if url.path == "/api/stream":
            owner = self._owner()
            if owner is not None:
                self._stream(owner, query)
            return
        if url.path == "/favicon.ico":
            self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
            return
        self._error(HTTPStatus.NOT_FOUND, "no such page")

    def do_POST(self) -> None:  # noqa: N802
        if urlsplit(self.path).path != "/api/login":
            self._error(HTTPStatus.NOT_FOUND, "no such page")
            return
        length = int(self.headers.get("Content-Length") or 0)
        if length > 4096:
            self._error(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, "too long")
            return
        form = parse_qs(self.rfile.read(length).decode("utf-8", "replace"))
        self._login((form.get("token") or [""])[0], redirect=None)

    # ------------------------------------------------------------- auth

    def _owner(self) -> str | None:
        """The caller's owner label ("" without tokens); None after answering 401."""
        tokens = self.viewer.tokens
        if tokens is None:
            return ""
        header = self.headers.get("Authorization")
        if header:
            owner = tokens.owner([("authorization", header)])
        else:
            owner = self.viewer.logins.owner(self._cookie() or "")
        if owner is None:
            self._error(HTTPStatus.UNAUTHORIZED, "this viewer requires the server's token")
        return owner

    def _cookie(self) -> str | None:
        try:
            jar = SimpleCookie(self.headers.get("Cookie") or "")
        except CookieError:
            return None
        morsel = jar.get(COOKIE)
        return morsel.value if morsel is not None else None

    def _login(self, token: str, redirect: str | None) -> None:
        """Check ``token``; set the login cookie; 303 to ``redirect``, or 204 without one."""
        tokens = self.viewer.tokens
        owner = "" if tokens is None else tokens.owner([("authorization", f"Bearer {token.strip()}")])
        if owner is None:
            self._error(HTTPStatus.UNAUTHORIZED, "the token is not accepted by this server")
            return
        if redirect is not None:
            self.send_response(HTTPStatus.SEE_OTHER)
            self.send_header("Location", redirect)
        else:
            self.send_response(HTTPStatus.NO_CONTENT)
        if tokens is not None:
            secure = "; Secure" if self.viewer.tls_context is not None else ""
            value = self.viewer.logins.add(owner)
            self.send_header(
                "Set-Cookie",
                f"{COOKIE}={value}; Path=/; HttpOnly; SameSite=Strict; Max-Age={LOGIN_SECONDS}{secure}",
            )
        self._common_headers()
        self.send_header("Content-Length", "0")
        self.end_headers()

    # ------------------------------------------------------------- answers

    def _common_headers(self) -> None:
        for key, value in SECURITY_HEADERS.items():
            self.send_header(key, value)
        self.send_header("Cache-Control", "no-store")

    def _send(self, status: HTTPStatus, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self._common_headers()
        self.end_headers()
        self.wfile.write(body)

    def _json(self, document: Any, status: HTTPStatus = HTTPStatus.OK) -> None:
        self._send(status, json.dumps(document).encode(), "application/json")

    def _error(self, status: HTTPStatus, message: str) -> None:
        self._json({"error": message}, status)

    def _static(self, name: str, content_type: str) -> None:
        body = resources.files(__package__).joinpath("static", name).read_bytes()
        self._send(HTTPStatus.OK, body, content_type)

    def _sessions(self, owner: str) -> None:
        feeds = self.viewer.feeds
        rows = []
        for session in feeds.visible(owner):
            world = session.world
            if world is None:
                continue
            rows.append({
                "id": feeds.alias(session), "scenario": world.scenario.name, "worlds": world.world_count,
                "agents": world.agent_count, "step": session.step_index,
                "viewers": feeds.watchers(session),
            })  # fmt: skip
        self._json({"sessions": rows, "auth": self.viewer.tokens is not None})

    def _stream(self, owner: str, query: dict[str, list[str]]) -> None:
        feeds = self.viewer.feeds
        session = feeds.find((query.get("session") or [""])[0], owner)
        if session is None or session.world is None:
            self._error(HTTPStatus.NOT_FOUND, "session: no such session (closed, expired, or not yours)")
            return
        try:
            world = int((query.get("world") or ["0"])[0])
            agent = int((query.get("agent") or ["-1"])[0])
            fps = int((query.get("fps") or [str(DEFAULT_FPS)])[0])
        except ValueError:
            self._error(HTTPStatus.BAD_REQUEST, "world, agent and fps must be integers")
            return
        if not 0 <= world < session.world.world_count:
            self._error(HTTPStatus.BAD_REQUEST, f"world: must be in [0, {session.world.world_count})")
            return
        if not self.viewer.streams.acquire(blocking=False):
            self._error(HTTPStatus.SERVICE_UNAVAILABLE, f"{MAX_STREAMS} viewers are watching already")
            return
        try:
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", "text/event-stream")
            self._common_headers()
            self.end_headers()
            with feeds.watch(session, world, agent) as (feed, handle):
                self._pump(session, feed, handle, 1.0 / min(max(fps, 1), MAX_FPS))
        except OSError:  # the viewer went away (or took nothing for SEND_TIMEOUT_SECONDS)
            pass
        finally:
            self.viewer.streams.release()

    def _pump(self, session: ViewedSession, feed: FrameFeed, handle: Watch, period: float) -> None:
        """Send the newest frame every ``period`` s until the session or the server goes."""
        feeds, stopping = self.viewer.feeds, self.viewer.stopping
        epoch, scene = -1, None
        last_sent = last_check = time.monotonic()
        while not stopping.is_set():
            frame = handle.take(feed)
            now = time.monotonic()
            if frame is not None:
                if frame.epoch != epoch:
                    scene, epoch = Scene.of(frame), frame.epoch
                    self._event("scene", scene_json(scene, ACTION_NAMES))
                self._event("frame", frame_json(frame, handle.agent, handle.dropped))
                last_sent = now
            elif now - last_sent > KEEPALIVE_SECONDS:
                self.wfile.write(b": keepalive\n\n")
                self.wfile.flush()
                last_sent = now
            if now - last_check > SESSION_CHECK_SECONDS:
                last_check = now
                if not feeds.is_open(session):
                    self._event("gone", {"reason": "the session was closed or expired"})
                    return
            stopping.wait(period)

    def _event(self, name: str, data: Any) -> None:
        self.wfile.write(f"event: {name}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n".encode())
        self.wfile.flush()
