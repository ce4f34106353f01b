"""Shared-token authentication: a `grpc.ServerInterceptor` in front of every service.

With `Tokens`, every rpc needs call metadata ``authorization: Bearer <token>`` with one
of the tokens, or it is refused UNAUTHENTICATED before its handler runs (unary and
streaming alike) — except the gRPC health service (``grpc.health.v1.Health/*``), which
probes such as ``swarmnav-health`` and a container HEALTHCHECK call without a token.
Server reflection needs the token like everything else (it describes the API to whoever
asks; ``grpcurl -H 'authorization: Bearer ...'`` sends one).

Tokens are kept only as SHA-256 digests and compared with `hmac.compare_digest` against
every accepted one (no early exit), so neither the time a refusal takes nor a repr,
log line or error message tells anything about a token. Each accepted token has an
owner label (``token 1``, ``token 2``, ... in file order): a session belongs to the
label of the token that created it, and is NOT_FOUND for every other token.

Where tokens come from: `load_tokens` (see `swarmnav.credentials` for the precedence and
the file format).
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import grpc
from swarmnav.credentials import (
    AUTHORIZATION,
    TOKEN_ENV,
    TOKEN_FILE_ENV,
    CredentialsError,
    check_token,
    exposure,
    read_token_file,
)

log = logging.getLogger(__name__)

#: Methods callable without a token: the health service, for probes and orchestrators.
EXEMPT_PREFIXES = ("/grpc.health.v1.Health/",)
MISSING = (
    "authorization: this server requires a token: send call metadata "
    "'authorization: Bearer <token>' (clients: --token-file or env SWARMNAV_TOKEN_FILE)"
)
MALFORMED = "authorization: expected 'Bearer <token>'"
REFUSED = "authorization: the token is not accepted by this server"


class Tokens:
    """The tokens a server accepts; its repr tells how many and from where, never a token.

    Args:
        tokens: the accepted tokens, each checked by `swarmnav.credentials.check_token`.
        source: where they came from, for messages (a path or an env var's name).
    """

    __slots__ = ("_digests", "source")

    def __init__(self, tokens: Sequence[str], source: str) -> None:
        if isinstance(tokens, str) or not tokens:
            raise CredentialsError(f"{source}: expected a non-empty sequence of tokens")
        for index, token in enumerate(tokens):
            check_token(token, f"{source} token {index + 1}")
        self._digests = tuple(_digest(token) for token in tokens)
        self.source = source

    def __len__(self) -> int:
        return len(self._digests)

    def __repr__(self) -> str:
        return f"Tokens({len(self)} from {self.source})"

    def owner(self, metadata: Sequence[tuple[str, Any]] | None) -> str | None:
        """The label (``token N``) of the accepted token in ``metadata``; None when none is."""
        label, _ = self._check(metadata)
        return label

    def _check(self, metadata: Sequence[tuple[str, Any]] | None) -> tuple[str | None, str]:
        """(label, "") for an accepted token, else (None, why it is refused)."""
        values = [value for key, value in metadata or () if key == AUTHORIZATION]
        if not values:
            return None, MISSING
        if len(values) > 1 or not isinstance(values[0], str):
            return None, MALFORMED
        scheme, _, token = values[0].partition(" ")
        if scheme.lower() != "bearer" or not token:
            return None, MALFORMED
        presented = _digest(token.strip())
        found = None
        for index, digest in enumerate(self._digests):  # every one: no early exit
            if hmac.compare_digest(digest, presented) and found is None:
                found = index
        if found is None:
            return None, REFUSED
        return f"token {found + 1}", ""


def _digest(token: str) -> bytes:
    return hashlib.sha256(token.encode("utf-8", "surrogateescape")).digest()


def load_tokens(token_file: str | os.PathLike[str] | None = None,
                environ: Mapping[str, str] | None = None) -> Tokens | None:
    """The server's tokens: ``token_file``, else env SWARMNAV_TOKEN_FILE, else env
    SWARMNAV_TOKEN (one token); None when no source gives any (no authentication).

    Logs a warning when the token file is readable by other users.

    Raises:
        CredentialsError: a missing, unreadable, empty or malformed source.
    """
    environ = os.environ if environ is None else environ
    if token_file is None and environ.get(TOKEN_FILE_ENV):
        token_file, what = environ[TOKEN_FILE_ENV], TOKEN_FILE_ENV
    else:
        what = "--token-file"
    if token_file is not None:
        tokens = Tokens(read_token_file(token_file, what=what), os.fspath(token_file))
        warning = exposure(token_file)
        if warning:
            log.warning("%s", warning)
        return tokens
    if environ.get(TOKEN_ENV):
        return Tokens([check_token(environ[TOKEN_ENV], TOKEN_ENV)], TOKEN_ENV)
    return None


def owner_of(tokens: Tokens | None) -> Callable[[grpc.ServicerContext], str]:
    """What a handler calls for the owner label of its caller ("" without authentication)."""
    if tokens is None:
        return lambda context: ""

    def owner(context: grpc.ServicerContext) -> str:
        return tokens.owner(context.invocation_metadata()) or ""

    return owner


class AuthInterceptor(grpc.ServerInterceptor):
    """Refuses UNAUTHENTICATED every call without an accepted token, except `EXEMPT_PREFIXES`."""

    def __init__(self, tokens: Tokens) -> None:
        self.tokens = tokens

    def intercept_service(
        self,
        continuation: Callable[[grpc.HandlerCallDetails], grpc.RpcMethodHandler | None],
        handler_call_details: grpc.HandlerCallDetails,
    ) -> grpc.RpcMethodHandler | None:
        method = handler_call_details.method
        if method.startswith(EXEMPT_PREFIXES):
            return continuation(handler_call_details)
        label, why = self.tokens._check(handler_call_details.invocation_metadata)
        if label is not None:
            return continuation(handler_call_details)
        # Refused before the request is even parsed; the same answer for unknown methods.
        return _refusal(continuation(handler_call_details), method, why)


def _refusal(handler: grpc.RpcMethodHandler | None, method: str, why: str) -> grpc.RpcMethodHandler:
    """A handler of ``handler``'s kind that aborts UNAUTHENTICATED with ``why``."""

    def abort(request: object, context: grpc.ServicerContext) -> Any:
        log.info("refused %s from %s: %s", method, context.peer(), why.split(": ", 1)[1])
        context.abort(grpc.StatusCode.UNAUTHENTICATED, why)

    request_streaming = bool(handler and handler.request_streaming)
    response_streaming = bool(handler and handler.response_streaming)
    if request_streaming and response_streaming:
        return grpc.stream_stream_rpc_method_handler(abort)
    if request_streaming:
        return grpc.stream_unary_rpc_method_handler(abort)
    if response_streaming:
        return grpc.unary_stream_rpc_method_handler(abort)
    return grpc.unary_unary_rpc_method_handler(abort)
