"""What the viewer reads of a server: its sessions and its tokens, as protocols of its own.

The viewer imports the simulator, never the service: the service's ``SessionStore`` and
``Tokens`` satisfy these protocols, and ``swarmnav-server`` (`swarmnav_server.cli.server`)
hands them to the `ViewerServer`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..sim.world import StepBatch, World

#: Called under a session's lock after each reset and step as (world, batch, actions or None,
#: step index); must not raise. The viewer's frame feed is one.
Observer = Callable[[World, StepBatch, np.ndarray | None, int], None]


class ViewedSession(Protocol):
    """One session as the viewer reads it (read its world's arrays under ``lock``)."""

    id: str  # never shown: the viewer lists aliases
    owner: str  # the label of the token that created it ("" without authentication)
    lock: threading.Lock
    observer: Observer | None  # the viewer sets its frame feed here while someone watches

    @property
    def world(self) -> World | None: ...  # None until a reset succeeds

    @property
    def step_index(self) -> int: ...


@runtime_checkable
class SessionSource(Protocol):
    """The open sessions of a server."""

    def open_sessions(self) -> Sequence[ViewedSession]:
        """The sessions open now, oldest first, without marking any as used."""
        ...


@runtime_checkable
class TokenCheck(Protocol):
    """The server's accepted tokens."""

    def owner(self, metadata: Sequence[tuple[str, Any]] | None) -> str | None:
        """The owner label of the accepted token in ``authorization`` metadata; None if none is."""
        ...
