"""Ask Linux to signal this process when its parent exits, however it exits (PR_SET_PDEATHSIG).

Used by the server's process group and by the trainer's local server; it lives in the client
package, the one layer both may import (standard library only).
"""

from __future__ import annotations

import ctypes
import signal
import sys

PR_SET_PDEATHSIG = 1  # prctl option: the signal a process gets when its parent exits
_LIBC = ctypes.CDLL(None) if sys.platform.startswith("linux") else None  # loaded before any fork


def die_with_parent(signum: int = signal.SIGTERM) -> None:
    """Have ``signum`` sent to this process when its parent exits (Linux; elsewhere nothing).

    Safe as a ``subprocess`` ``preexec_fn``: libc is loaded at import, not in the child.
    """
    if _LIBC is not None:
        _LIBC.prctl(PR_SET_PDEATHSIG, signum, 0, 0, 0)
