"""A Foxglove WebSocket client in the standard library, enough for tests: the RFC 6455
handshake offering ``foxglove.websocket.v1``, text frames out (masked, as a client must),
text and binary frames in, control frames answered or skipped. Every read is bounded by
the socket's timeout."""

from __future__ import annotations

import base64
import json
import os
import socket
import struct


class FoxgloveClient:
    def __init__(self, host: str, port: int, timeout: float = 10.0) -> None:
        self.sock = socket.create_connection((host, port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                           "Sec-WebSocket-Version: 13\r\n"
                           "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError("the server closed during the handshake")
            head += chunk
        lines = head.decode().split("\r\n")
        if " 101 " not in lines[0]:
            raise ConnectionError(f"handshake refused: {lines[0]}")
        self.headers = {k.strip().lower(): v.strip()
                        for k, v in (x.split(":", 1) for x in lines[1:] if ":" in x)}

    def _exact(self, n: int) -> bytes:
        b = b""
        while len(b) < n:
            chunk = self.sock.recv(n - len(b))
            if not chunk:
                raise ConnectionError("the server closed the connection")
            b += chunk
        return b

    def recv(self) -> str | bytes:
        """The next text (str) or binary (bytes) message."""
        while True:
            b0, b1 = self._exact(2)
            op, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._exact(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._exact(8))[0]
            payload = self._exact(n)  # a server's frames are not masked
            if op == 0x1:
                return payload.decode()
            if op == 0x2:
                return payload
            if op == 0x8:
                raise ConnectionError("the server closed the connection")
            if op == 0x9:
                self._send(0xA, payload)  # ping: pong

    def json(self) -> dict:
        m = self.recv()
        assert isinstance(m, str), f"expected a text message, got {len(m)} bytes"
        return json.loads(m)

    @staticmethod
    def data(m: bytes) -> tuple[int, int, dict]:
        """A message-data frame: (subscription id, time in ns, payload as JSON)."""
        assert m[0] == 1, f"not message data: {m[:20]!r}"
        sub, ts = struct.unpack("<IQ", m[1:13])
        return sub, ts, json.loads(m[13:])

    def _send(self, op: int, payload: bytes) -> None:
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x80 | op])
        head += (bytes([0x80 | n]) if n < 126 else
                 bytes([0x80 | 126]) + struct.pack(">H", n) if n < 1 << 16 else
                 bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def send(self, msg: dict) -> None:
        self._send(0x1, json.dumps(msg).encode())

    def close(self) -> None:
        try:
            self._send(0x8, b"")
        except OSError:
            pass
        self.sock.close()
