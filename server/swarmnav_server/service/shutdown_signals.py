"""Wait on the main thread for SIGTERM or SIGINT, with no Python work in the handler."""

from __future__ import annotations

import signal
import socket

SHUTDOWN_SIGNALS = (signal.SIGTERM, signal.SIGINT)


class ShutdownSignals:
    """Installs handlers for SIGTERM and SIGINT; `wait` blocks until one arrives.

    The handlers do nothing in Python; the signal's number reaches a socket through
    ``signal.set_wakeup_fd``. (A handler that set an Event could deadlock: it runs on the
    main thread, maybe while that thread holds the Event's lock inside ``wait()``.)
    Must be created on the main thread.
    """

    def __init__(self) -> None:
        self._wakeup, notify = socket.socketpair()
        notify.setblocking(False)
        self._notify = notify  # kept open for as long as the wakeup fd points at it
        signal.set_wakeup_fd(notify.fileno(), warn_on_full_buffer=False)
        for signum in SHUTDOWN_SIGNALS:
            signal.signal(signum, lambda *_: None)

    def wait(self) -> signal.Signals:
        """Block until SIGTERM or SIGINT; return which."""
        while True:
            received = self._wakeup.recv(1)[0]
            if received in SHUTDOWN_SIGNALS:
                return signal.Signals(received)
