"""The environment's end of ML-Agents' gRPC link: it dials the trainer and makes one Exchange at a time.

In ML-Agents the Python trainer is the gRPC server (``UnityToExternalProto``, one
unary ``Exchange``) and the environment its client: each call carries the
environment's output, each response the trainer's next input. The trainer hands calls
to its main thread one by one, so exactly one call may be in flight, and it may take
any time to answer (it answers when the user calls ``step``): calls have no deadline
and are never retried, since a retried call desynchronises the trainer.

The trainer has closed when a response carries a header status other than 200 (400
from ``env.close()``), or when a call ends CANCELLED or UNAVAILABLE (its server
stopped, or it is gone): `exchange` then returns None.
"""

from __future__ import annotations

import logging
import time

import grpc

from .proto import header_pb2, unity_message_pb2, unity_output_pb2, unity_to_external_pb2_grpc

LOG = logging.getLogger(__name__)
STATUS_OK = 200
STATUS_CLOSING = 400
CLOSED_CODES = (grpc.StatusCode.CANCELLED, grpc.StatusCode.UNAVAILABLE)
# mlagents_envs sets no message size options: its server receives at most gRPC's default.
TRAINER_MAX_RECEIVE_BYTES = 4 * 1024 * 1024
_INTERRUPT_POLL_S = 0.5  # how often a waiting call looks at `interrupt`'s flag


class CommunicatorError(RuntimeError):
    """The link failed in a way that is not the trainer closing it."""


class Communicator:
    """A channel to the trainer at ``host:port`` (mlagents_envs listens on ``[::]:port``)."""

    def __init__(self, port: int, host: str = "localhost") -> None:
        self.target = f"{host}:{port}"
        self._channel = grpc.insecure_channel(self.target)
        self._exchange = unity_to_external_pb2_grpc.UnityToExternalProtoStub(self._channel).Exchange
        self._interrupted = False

    def connect(self, timeout: float | None) -> bool:
        """Wait until the trainer listens (``timeout`` None: for ever); False if interrupted.

        Raises:
            CommunicatorError: nothing listened within ``timeout`` seconds.
        """
        ready = grpc.channel_ready_future(self._channel)
        deadline = None if timeout is None else time.monotonic() + timeout
        try:
            while not self._interrupted:
                left = _INTERRUPT_POLL_S if deadline is None else deadline - time.monotonic()
                try:
                    ready.result(timeout=max(min(left, _INTERRUPT_POLL_S), 0.0))
                    return True
                except grpc.FutureTimeoutError:
                    if deadline is not None and time.monotonic() >= deadline:
                        raise CommunicatorError(
                            f"no ML-Agents trainer listening on {self.target} within {timeout:g} s"
                        ) from None
            return False
        finally:
            ready.cancel()

    def exchange(
        self, output: unity_output_pb2.UnityOutputProto | None = None, status: int = STATUS_OK
    ) -> unity_message_pb2.UnityMessageProto | None:
        """Send ``output``; the trainer's response, or None once it has closed.

        Raises:
            CommunicatorError: the call failed otherwise (a wrong peer, a message too large).
        """
        request = unity_message_pb2.UnityMessageProto(header=header_pb2.HeaderProto(status=status))
        if output is not None:
            request.unity_output.CopyFrom(output)
            size = request.ByteSize()
            if size > TRAINER_MAX_RECEIVE_BYTES:
                raise CommunicatorError(
                    f"a message of {size} bytes exceeds the {TRAINER_MAX_RECEIVE_BYTES} bytes "
                    "mlagents_envs receives: use fewer agents or worlds"
                )
        if self._interrupted:
            return None
        future = self._exchange.future(request)  # no deadline, no retry
        try:
            while True:
                try:
                    response = future.result(timeout=_INTERRUPT_POLL_S)
                    break
                except grpc.FutureTimeoutError:
                    if self._interrupted:
                        future.cancel()
                        return None
        except grpc.RpcError as exc:
            code = exc.code()
            if code in CLOSED_CODES:
                LOG.info("the trainer closed the connection (%s)", code.name)
                return None
            message = f"Exchange with {self.target} failed: {code.name}: {exc.details()}"
            raise CommunicatorError(message) from None
        if response.header.status != STATUS_OK:
            LOG.info("the trainer closed the environment (status %d)", response.header.status)
            return None
        return response

    def interrupt(self) -> None:
        """Make the call in flight end (within half a second) and later calls return None.

        Meant for a signal handler: it only sets a flag, which `exchange` reads between
        slices of its wait; the call is then cancelled from the main thread's own code.
        """
        self._interrupted = True

    def close(self) -> None:
        self._channel.close()
