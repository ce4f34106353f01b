"""The shared token and the TLS files of a swarmnav connection, read and checked.

Token sources, the same for the server, the clients and the trainer; the first given wins:

1. a token file named by the caller (``token_file=``, ``--token-file``, ``tokenFile``),
2. a token given by the caller (``token=``; the APIs only: a command line is visible to
   every user of the machine, so no command takes a token itself),
3. the file named by env ``SWARMNAV_TOKEN_FILE``,
4. the token in env ``SWARMNAV_TOKEN``.

Giving both 1 and 2 is an error. A token file holds one token per line (a server's may
hold several: each one is accepted); blank lines and lines starting with ``#`` are
skipped, surrounding whitespace is dropped. A token is 16 to 1024 characters of RFC 6750's
``b64token`` alphabet (``A-Z a-z 0-9 - . _ ~ + /``, then ``=`` padding), e.g. the output of
``python -c 'import secrets; print(secrets.token_urlsafe(32))'``. It travels as call
metadata ``authorization: Bearer <token>``.

No message, repr or exception here contains a token: errors name the source and the line.
"""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import grpc

TOKEN_FILE_ENV = "SWARMNAV_TOKEN_FILE"
TOKEN_ENV = "SWARMNAV_TOKEN"
AUTHORIZATION = "authorization"  # gRPC metadata keys are lower case
BEARER = "Bearer "
MIN_TOKEN_CHARS = 16
MAX_TOKEN_CHARS = 1024
MAX_TOKEN_FILE_BYTES = 1 << 20
MAX_PEM_BYTES = 1 << 20
_B64TOKEN = re.compile(r"[A-Za-z0-9\-._~+/]+=*")


class CredentialsError(ValueError):
    """A token or TLS file is missing, unreadable or malformed; the message never holds a token."""


def check_token(token: object, where: str) -> str:
    """``token`` if it is a well-formed token, else `CredentialsError` naming ``where``."""
    if not isinstance(token, str):
        raise CredentialsError(f"{where}: expected a str token, got {type(token).__name__}")
    if not MIN_TOKEN_CHARS <= len(token) <= MAX_TOKEN_CHARS:
        raise CredentialsError(
            f"{where}: a token is {MIN_TOKEN_CHARS} to {MAX_TOKEN_CHARS} characters, this one has "
            f"{len(token)}; make one with: python -c 'import secrets; print(secrets.token_urlsafe(32))'"
        )
    if not _B64TOKEN.fullmatch(token):
        raise CredentialsError(
            f"{where}: a token holds only A-Z a-z 0-9 - . _ ~ + / (then = padding); this one has "
            "other characters (spaces, quotes, non-ASCII?)"
        )
    return token


def read_token_file(path: str | os.PathLike[str], *, what: str = "token file") -> list[str]:
    """The tokens of ``path``, one per line (blank lines and ``#`` comments skipped).

    Raises:
        CredentialsError: unreadable, too large, not UTF-8, no token, or a malformed line.
    """
    where = f"{what} {os.fspath(path)}"
    try:
        with open(path, "rb") as file:
            data = file.read(MAX_TOKEN_FILE_BYTES + 1)
    except OSError as exc:
        raise CredentialsError(f"{where}: cannot read it ({exc.strerror or type(exc).__name__})") from None
    if len(data) > MAX_TOKEN_FILE_BYTES:
        raise CredentialsError(f"{where}: larger than {MAX_TOKEN_FILE_BYTES} bytes; is it a token file?")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise CredentialsError(f"{where}: not UTF-8 text") from None
    tokens = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if line and not line.startswith("#"):
            tokens.append(check_token(line, f"{where} line {number}"))
    if not tokens:
        raise CredentialsError(f"{where}: holds no token (it is empty, or only blank lines and # comments)")
    return tokens


def exposure(path: str | os.PathLike[str]) -> str | None:
    """A warning when other users may read the token file ``path`` (group or world bits), else None.

    Only a warning: secrets that orchestrators mount (Docker, Kubernetes) are often 0444/0644.
    """
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if os.name != "posix" or not mode & (stat.S_IRGRP | stat.S_IROTH):
        return None
    return (
        f"token file {os.fspath(path)} is readable by other users (mode {stat.S_IMODE(mode):04o}); "
        f"chmod 600 it"
    )


def resolve_client_token(
    token: str | None = None,
    token_file: str | os.PathLike[str] | None = None,
    environ: Mapping[str, str] | None = None,
) -> str | None:
    """The one token a client sends, by the precedence above; None when no source gives one.

    Raises:
        CredentialsError: both ``token`` and ``token_file``, a malformed token, or a token
            file that does not hold exactly one token.
    """
    if token is not None and token_file is not None:
        raise CredentialsError("token, token_file: give one, not both")
    if token_file is not None:
        return _single(token_file, "token_file")
    if token is not None:
        return check_token(token, "token")
    environ = os.environ if environ is None else environ
    if environ.get(TOKEN_FILE_ENV):
        return _single(environ[TOKEN_FILE_ENV], TOKEN_FILE_ENV)
    if environ.get(TOKEN_ENV):
        return check_token(environ[TOKEN_ENV], TOKEN_ENV)
    return None


def _single(path: str | os.PathLike[str], name: str) -> str:
    tokens = read_token_file(path, what=name)
    if len(tokens) != 1:
        raise CredentialsError(
            f"{name} {os.fspath(path)}: holds {len(tokens)} tokens; a client's token file holds one"
        )
    return tokens[0]


def auth_metadata(token: str | None) -> tuple[tuple[str, str], ...]:
    """The call metadata that carries ``token`` (none without one)."""
    return () if token is None else ((AUTHORIZATION, BEARER + token),)


def read_pem(path: str | os.PathLike[str], what: str, marker: str) -> bytes:
    """The bytes of the PEM file ``path``, which must hold a ``-----BEGIN ...{marker}-----`` block.

    Raises:
        CredentialsError: unreadable, too large, or no such block.
    """
    where = f"{what} {os.fspath(path)}"
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise CredentialsError(f"{where}: cannot read it ({exc.strerror or type(exc).__name__})") from None
    if len(data) > MAX_PEM_BYTES:
        raise CredentialsError(f"{where}: larger than {MAX_PEM_BYTES} bytes; is it a PEM file?")
    if not re.search(rb"-----BEGIN [A-Z0-9 ]*" + marker.encode() + rb"-----", data):
        raise CredentialsError(f"{where}: no PEM '-----BEGIN ...{marker}-----' block in it")
    return data


def open_channel(
    target: str,
    *,
    tls_ca: str | os.PathLike[str] | None = None,
    tls_server_name: str | None = None,
    options: Sequence[tuple[str, Any]] = (),
) -> grpc.Channel:
    """A channel to ``target``: TLS trusting the PEM CA bundle ``tls_ca``, else plaintext.

    ``tls_server_name`` overrides the name the server's certificate must hold (default:
    the host of ``target``).

    Raises:
        CredentialsError: ``tls_ca`` cannot be read or holds no certificate, or
            ``tls_server_name`` without ``tls_ca``.
    """
    options = list(options)
    if tls_ca is None:
        if tls_server_name is not None:
            raise CredentialsError("tls_server_name: needs tls_ca (TLS)")
        return grpc.insecure_channel(target, options=options)
    roots = read_pem(tls_ca, "tls_ca", "CERTIFICATE")
    if tls_server_name is not None:
        options.append(("grpc.ssl_target_name_override", tls_server_name))
    return grpc.secure_channel(target, grpc.ssl_channel_credentials(root_certificates=roots), options=options)
