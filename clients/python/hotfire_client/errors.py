"""HotfireError: a failed call to hotfired or a refused request, with the gRPC status code.

Every error the package raises for the server's answers is a HotfireError carrying the gRPC code
(grpc.StatusCode) and the server's message, which names what is wrong and where. Errors found on
the client before anything is sent (a bad batch, a bad option) are HotfireError with
INVALID_ARGUMENT too, so that callers catch one type.
"""

from __future__ import annotations

import grpc


# The reason the server attaches to a few statuses (the `hotfire-reason` trailing metadata).
# SESSION_LOST, with ABORTED: the session named died with the server instance that held it (it
# stopped, restarted, or the call reached another instance behind a proxy, docs/scaling.md). No
# retry of the call can find it; only a new session for the run can go on (gRPC's "retry at a
# higher level"). A stream taken over by another client is ABORTED too, without the reason.
REASON_TRAILER = "hotfire-reason"
SESSION_LOST = "session-lost"


def reason_of(error: object) -> str:
    """The hotfire-reason trailer of a grpc.RpcError; "" when there is none."""
    try:
        trailers = error.trailing_metadata() or ()  # type: ignore[attr-defined]
    except Exception:  # not a call's error (e.g. a channel that never connected)
        return ""
    for key, value in trailers:
        if key == REASON_TRAILER:
            return str(value.decode("utf-8", "replace") if isinstance(value, bytes) else value)[:64]
    return ""


class HotfireError(Exception):
    """A gRPC status: `code` (grpc.StatusCode), `message` (the server's details) and `reason`
    (the server's hotfire-reason, "" when none)."""

    def __init__(self, code: grpc.StatusCode, message: str, reason: str = "") -> None:
        super().__init__("%s: %s" % (code.name, message))
        self.code = code
        self.message = message
        self.reason = reason

    @property
    def session_lost(self) -> bool:
        """True when the session is gone with its server instance (start the run again)."""
        return bool(self.code == grpc.StatusCode.ABORTED and self.reason == SESSION_LOST)

    @classmethod
    def from_rpc_error(cls, error: BaseException, context: str = "") -> HotfireError:
        """The HotfireError of a grpc.RpcError (a call that ended with a status)."""
        code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
        details = error.details() if hasattr(error, "details") else str(error)
        message = str(details or "")
        if context:
            message = "%s: %s" % (context, message)
        return cls(code or grpc.StatusCode.UNKNOWN, message, reason_of(error))


def invalid_argument(message: str) -> HotfireError:
    return HotfireError(grpc.StatusCode.INVALID_ARGUMENT, message)


def failed_precondition(message: str) -> HotfireError:
    return HotfireError(grpc.StatusCode.FAILED_PRECONDITION, message)
