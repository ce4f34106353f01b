"""Errors the server returns, one class per gRPC status code.

The server refuses a bad request with a status and a message that names the field;
:func:`error_from_rpc` turns that status into a :class:`SwarmnavError` subclass that
keeps the message. Mistakes the client can see before sending raise ``ValueError`` or
``TypeError`` instead, and nothing is sent.
"""

from __future__ import annotations

import grpc


class SwarmnavError(Exception):
    """The server refused a request (or could not be reached).

    Attributes:
        code: The gRPC status code.
        details: The server's message, which names the offending field.
    """

    def __init__(self, code: grpc.StatusCode, details: str) -> None:
        super().__init__(f"{code.name}: {details}")
        self.code = code
        self.details = details


class InvalidArgumentError(SwarmnavError):
    """A request field is malformed or out of range (INVALID_ARGUMENT)."""


class NotFoundError(SwarmnavError):
    """The session or scenario named does not exist, e.g. after Close (NOT_FOUND)."""


class ResourceExhaustedError(SwarmnavError):
    """A server limit would be exceeded: sessions, agents, message size (RESOURCE_EXHAUSTED)."""


class FailedPreconditionError(SwarmnavError):
    """The session is not in a state to accept the request (FAILED_PRECONDITION)."""


class UnavailableError(SwarmnavError):
    """The server could not be reached, after the client's retries (UNAVAILABLE)."""


class DeadlineExceededError(SwarmnavError):
    """The call did not finish within the client's timeout (DEADLINE_EXCEEDED)."""


class UnauthenticatedError(SwarmnavError):
    """The server needs a token and got none or a wrong one (UNAUTHENTICATED); give the
    client ``token_file=`` (or env SWARMNAV_TOKEN_FILE)."""


class InternalError(SwarmnavError):
    """The server failed while handling the request (INTERNAL)."""


_CLASSES: dict[grpc.StatusCode, type[SwarmnavError]] = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgumentError,
    grpc.StatusCode.NOT_FOUND: NotFoundError,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhaustedError,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPreconditionError,
    grpc.StatusCode.UNAVAILABLE: UnavailableError,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceededError,
    grpc.StatusCode.INTERNAL: InternalError,
    grpc.StatusCode.UNAUTHENTICATED: UnauthenticatedError,
}


def error_from_status(code: grpc.StatusCode, details: str | None) -> SwarmnavError:
    """The :class:`SwarmnavError` subclass for ``code``, carrying ``details``."""
    return _CLASSES.get(code, SwarmnavError)(code, details or "")


def error_from_rpc(error: grpc.RpcError) -> SwarmnavError:
    """Convert a failed call (a ``grpc.RpcError`` that is also a ``grpc.Call``)."""
    code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
    details = error.details() if hasattr(error, "details") else str(error)
    return error_from_status(code, details)
