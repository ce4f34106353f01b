"""The viewer reads the service's sessions and tokens through protocols of its own."""

from __future__ import annotations

import inspect

from swarmnav_server.service.auth import Tokens
from swarmnav_server.service.sessions import SessionStore
from swarmnav_server.viewer.protocol import SessionSource, TokenCheck, ViewedSession


def test_the_service_store_and_tokens_satisfy_the_viewer_protocols():
    store = SessionStore(max_sessions=2, idle_timeout=60.0)
    assert isinstance(store, SessionSource)
    assert isinstance(Tokens(["a" * 32], "test"), TokenCheck)
    session = store.create(owner="token 1")
    (listed,) = store.open_sessions()
    assert listed is session and (session.world, session.step_index, session.owner) == (None, 0, "token 1")
    members = {name for name, _ in inspect.getmembers(ViewedSession) if not name.startswith("_")}
    members |= set(inspect.get_annotations(ViewedSession))
    assert {"id", "owner", "lock", "observer", "world", "step_index"} <= members
    assert all(hasattr(session, name) for name in members), members - set(dir(session))
