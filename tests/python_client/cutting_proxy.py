"""A TCP proxy that breaks gRPC streams at the points tests/data/resume_scenarios.json names.

It reads the HTTP/2 frames of each direction (plaintext, prior knowledge, as gRPC speaks it) and
counts the gRPC messages in their DATA frames (a 5-byte prefix: compressed flag, big-endian
length; then the message), without decoding them. For the N-th connection it accepts, the
scenario's N-th rule (none: pass everything) may say:

  hold_server_after: m   after the m-th server message, forward no more server bytes (they are
                         still read and counted): the client stops hearing from the server.
  cut: {side, message, at}
                         when the `message`-th message read from `side` ("client" or "server")
                         on this connection reaches its end (at "end") or the middle of its
                         body (at "middle"), forward the bytes up to that point (unless held)
                         and shut both sockets down.

tests/client/resume_scenarios_test.cc has the same proxy in C++; the two read the same file.
"""

import select
import socket
import struct
import threading

PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n"
DATA_FRAME = 0
PADDED = 0x8


class MessageCounter:
    """Counts the gRPC messages of one direction of an HTTP/2 connection."""

    def __init__(self, is_client):
        self._preface = len(PREFACE) if is_client else 0
        self._header = b""          # frame header being read
        self._payload = 0           # frame payload bytes left
        self._data = False          # the frame is DATA
        self._pad_pending = False   # PADDED: the pad length byte is next
        self._padding = 0           # trailing padding bytes of this frame
        self._prefix = b""          # gRPC message prefix being read
        self._body = 0              # message body bytes left
        self._body_len = 0
        self.messages = 0           # messages whose prefix has been read (the current one included)
        self.ended = 0              # messages read to their end

    def feed(self, data):
        """Yields (offset, message, "middle"|"end") for the points in `data` (offset: bytes of
        data up to and including the point)."""
        i, n = 0, len(data)
        while i < n:
            if self._preface:
                take = min(self._preface, n - i)
                self._preface -= take
                i += take
                continue
            if self._payload == 0:
                need = 9 - len(self._header)
                self._header += data[i:i + need]
                i += min(need, n - i)
                if len(self._header) == 9:
                    length = int.from_bytes(self._header[0:3], "big")
                    ftype, flags = self._header[3], self._header[4]
                    self._header = b""
                    self._payload = length
                    self._data = ftype == DATA_FRAME
                    self._pad_pending = self._data and bool(flags & PADDED) and length > 0
                    self._padding = 0
                continue
            if not self._data:
                take = min(self._payload, n - i)
                self._payload -= take
                i += take
                continue
            if self._pad_pending:
                self._padding = data[i]
                self._pad_pending = False
                self._payload -= 1
                i += 1
                continue
            if self._payload == self._padding:  # only padding left
                take = min(self._payload, n - i)
                self._payload -= take
                self._padding -= take
                i += take
                continue
            avail = min(self._payload - self._padding, n - i)
            if self._body == 0 and len(self._prefix) < 5:
                take = min(5 - len(self._prefix), avail)
                self._prefix += data[i:i + take]
                i += take
                self._payload -= take
                if len(self._prefix) == 5:
                    self._body_len = struct.unpack(">I", self._prefix[1:5])[0]
                    self._body = self._body_len
                    self.messages += 1
                    if self._body_len == 0:
                        self._prefix = b""
                        self.ended += 1
                        yield i, self.messages, "middle"
                        yield i, self.messages, "end"
                continue
            middle_left = self._body - (self._body_len - self._body_len // 2)
            take = min(self._body, avail)
            if 0 < middle_left <= take:
                yield i + middle_left, self.messages, "middle"
            self._body -= take
            self._payload -= take
            i += take
            if self._body == 0:
                self._prefix = b""
                self.ended += 1
                yield i, self.messages, "end"


class CuttingProxy:
    """Listens on 127.0.0.1 (an ephemeral port) and forwards to 127.0.0.1:upstream_port,
    applying rules[k] (a dict from the scenario file) to the k-th connection accepted."""

    def __init__(self, upstream_port, rules):
        self._upstream = upstream_port
        self._rules = list(rules)
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind(("127.0.0.1", 0))
        self._listener.listen(16)
        self.port = self._listener.getsockname()[1]
        self.connections = 0
        self.cuts = 0
        self._lock = threading.Lock()
        self._stop = False
        self._threads = []
        self._accepter = threading.Thread(target=self._accept_loop, daemon=True)
        self._accepter.start()

    def close(self):
        self._stop = True
        try:
            self._listener.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._listener.close()
        self._accepter.join()
        for t in self._threads:
            t.join()

    def _accept_loop(self):
        while not self._stop:
            try:
                client, _ = self._listener.accept()
            except OSError:
                return
            try:
                server = socket.create_connection(("127.0.0.1", self._upstream))
            except OSError:
                client.close()
                continue
            with self._lock:
                index = self.connections
                self.connections += 1
            rule = self._rules[index] if index < len(self._rules) else {}
            t = threading.Thread(target=self._pump, args=(client, server, rule), daemon=True)
            self._threads.append(t)
            t.start()

    def _pump(self, client, server, rule):
        counters = {"client": MessageCounter(True), "server": MessageCounter(False)}
        hold_after = rule.get("hold_server_after")
        cut = rule.get("cut")
        held = False
        done = False
        while not done and not self._stop:
            readable, _, _ = select.select([client, server], [], [], 0.1)
            for sock in readable:
                side = "client" if sock is client else "server"
                to = server if side == "client" else client
                try:
                    data = sock.recv(65536)
                except OSError:
                    data = b""
                if not data:
                    done = True
                    break
                forward_until = len(data)
                cut_here = False
                hold_from = None
                for offset, message, at in counters[side].feed(data):
                    if side == "server" and hold_after is not None and at == "end" and message == hold_after \
                            and hold_from is None and not held:
                        hold_from = offset
                    if cut and cut["side"] == side and cut["message"] == message and cut["at"] == at:
                        forward_until = offset
                        cut_here = True
                        break
                if side == "server" and held:
                    forward_until = 0
                elif hold_from is not None:
                    forward_until = min(forward_until, hold_from)
                    held = True
                try:
                    if forward_until:
                        to.sendall(data[:forward_until])
                except OSError:
                    done = True
                    break
                if cut_here:
                    with self._lock:
                        self.cuts += 1
                    done = True
                    break
        for s in (client, server):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()
