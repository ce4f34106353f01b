"""The gRPC service: request conversion and validation, sessions, the server.

`SimulatorServer` (with `ServerOptions`) is the entry point; `swarmnav-server` runs it.
"""

from .server import ServerOptions, SimulatorServer

__all__ = ["ServerOptions", "SimulatorServer"]
