"""The bridge's UDP socket: receives datagrams, lets the Translator judge them, answers
greetings, hands targets to a callback, sends status datagrams to the greeted client.

No ROS here (the node hwall_unity_bridge wires it to /hwall/target and /hwall/status; the
tests and the benchmark run it alone). Bound to 127.0.0.1 unless another host is given.
Nothing a sender does ends `serve()`: an exception while handling one datagram is counted in
`internal_errors`, logged (rate-limited) and the loop goes on.
"""

from __future__ import annotations

import ipaddress
import socket
import threading
import time
import traceback
from typing import Callable

from hwall_py.bridge import protocol
from hwall_py.bridge.translator import Target, Translator

RECEIVE_BYTES = 2048  # larger datagrams arrive truncated and are rejected for their size


class BridgeServer:
    def __init__(self, translator: Translator, host: str = "127.0.0.1", port: int = 0,
                 on_target: Callable[[Target], None] | None = None,
                 log: Callable[[str], None] | None = None, receive_buffer_bytes: int = 1 << 20):
        """port 0: any free port (see `address`). Raises OSError if the address cannot be bound."""
        self.translator = translator
        self._on_target = on_target or (lambda target: None)
        self._log = log or (lambda text: None)
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer_bytes)
            self._socket.bind((host, port))
        except OSError as e:
            self._socket.close()
            raise OSError(f"Unity bridge: cannot bind UDP {host}:{port} ({e}); choose another ~host/~port") from e
        # Blocking, without a timeout (a timeout costs a poll() per datagram): stop() wakes the
        # loop with an empty datagram of its own.
        self._socket.settimeout(None)
        self._stop = threading.Event()
        self._send_lock = threading.Lock()
        self.received = 0
        self.last_received_s = 0.0  # time.monotonic() of the last datagram handled
        self.internal_errors = 0
        self._last_error_log_s = -1e9
        if not ipaddress.ip_address(socket.gethostbyname(host)).is_loopback:
            self._log(f"listening on {host}: any host that can reach it and greets may send targets")

    @property
    def address(self) -> tuple[str, int]:
        return self._socket.getsockname()

    def serve(self) -> None:
        """Receives until stop(); call from a thread of its own."""
        receive = self._socket.recvfrom
        stopping = self._stop.is_set
        while not stopping():
            try:
                data, sender = receive(RECEIVE_BYTES)
            except OSError as e:
                if stopping():
                    break
                self._error(f"receive failed: {e}")
                time.sleep(0.01)  # a closed socket must not spin
                continue
            if stopping():
                break
            self.handle(data, sender)

    def handle(self, data: bytes, sender) -> None:
        """One datagram (serve()'s body; public for a caller with its own loop)."""
        self.received += 1
        now = self.last_received_s = time.monotonic()
        try:
            outcome = self.translator.handle(data, sender, now)
            if outcome.reply is not None:
                self._send(outcome.reply, sender)
            if outcome.target is not None:
                self._on_target(outcome.target)
        except Exception:  # noqa: BLE001 - garbage must never end the loop; counted and logged
            self.internal_errors += 1
            self._error(f"internal error on a {len(data)}-byte datagram from {sender}:\n{traceback.format_exc()}")

    def send_status(self, status: protocol.BridgeStatus) -> bool:
        """Sends a status datagram to the greeted client; False when there is none yet."""
        client = self.translator.client
        if client is None:
            return False
        self._send(protocol.encode_status(status), client)
        return True

    def stop(self) -> None:
        """Ends serve() (at once: an empty datagram wakes its receive)."""
        if self._stop.is_set():
            return
        self._stop.set()
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as wake:
                host, port = self._socket.getsockname()
                wake.sendto(b"", ("127.0.0.1" if host == "0.0.0.0" else host, port))
        except OSError:
            pass

    def close(self) -> None:
        """stop(), then closes the socket; join serve()'s thread in between if it must not see
        a closed socket."""
        self.stop()
        self._socket.close()

    def _send(self, data: bytes, address) -> None:
        try:
            with self._send_lock:
                self._socket.sendto(data, address)
        except OSError as e:  # a vanished client must not stop the bridge
            self._error(f"send to {address} failed: {e}")

    def _error(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_error_log_s >= 5.0:
            self._last_error_log_s = now
            self._log(text)


__all__ = ["BridgeServer"]
