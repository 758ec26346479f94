"""HotfireError: a failed call to hotfired or a refused request, with the gRPC status code.

Every error the package raises for the server's answers is a HotfireError carrying the gRPC code
(grpc.StatusCode) and the server's message, which names what is wrong and where. Errors found on
the client before anything is sent (a bad batch, a bad option) are HotfireError with
INVALID_ARGUMENT too, so that callers catch one type.
"""

import grpc


class HotfireError(Exception):
    """A gRPC status: `code` (grpc.StatusCode) and `message` (the server's details)."""

    def __init__(self, code, message):
        super().__init__("%s: %s" % (code.name, message))
        self.code = code
        self.message = message

    @classmethod
    def from_rpc_error(cls, error, context=""):
        """The HotfireError of a grpc.RpcError (a call that ended with a status)."""
        code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
        details = error.details() if hasattr(error, "details") else str(error)
        message = details or ""
        if context:
            message = "%s: %s" % (context, message)
        return cls(code or grpc.StatusCode.UNKNOWN, message)


def invalid_argument(message):
    return HotfireError(grpc.StatusCode.INVALID_ARGUMENT, message)


def failed_precondition(message):
    return HotfireError(grpc.StatusCode.FAILED_PRECONDITION, message)
