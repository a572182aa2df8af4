"""A reference Unity client: sends exactly what the authors' Unity scripts send (the greeting,
a blocking wait for one reply, then 20-byte datagrams from one UDP socket), for the tests,
the benchmark and anyone without Unity. Reads our status datagrams too, which their client
does not.

    with UnityClient(("127.0.0.1", 5005)) as c:
        print(c.connect())                                  # the server's reply text
        c.send_wall(math.radians(15), (0.8, 0.1, 0.5))      # orientation 195 deg, mm
        status = c.receive_status()
"""

from __future__ import annotations

import socket
import time

from hwall_py.bridge import protocol

# Their scene's seven sampled orientations (degrees, their convention): 135, 150, ..., 225.
AUTHORS_SAMPLES_DEG = tuple(protocol.STRAIGHT_AHEAD_DEG + 15.0 * k for k in range(-3, 4))


def authors_snap_deg(orientation_deg: float) -> float:
    """Their scene's snapping: the nearest of the seven samples (ties: the lower)."""
    return min(AUTHORS_SAMPLES_DEG, key=lambda s: (abs(s - orientation_deg), s))


class UnityClient:
    def __init__(self, server: tuple[str, int], timeout_s: float = 2.0):
        self.server = server
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.settimeout(timeout_s)

    def __enter__(self) -> "UnityClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def address(self) -> tuple[str, int]:
        return self._socket.getsockname()

    def connect(self, greeting: bytes = protocol.GREETING) -> str:
        """Their OnTriggerEnter: SendTo(greeting), then ReceiveFrom one datagram, logged as ASCII.
        Raises socket.timeout when no server answers."""
        self._socket.sendto(greeting, self.server)
        data, _ = self._socket.recvfrom(1024)
        return data.decode("ascii", errors="replace")

    def send(self, orientation_deg: float, x_mm: float, y_mm: float, z_mm: float, roughness: float = 0.0) -> None:
        """Their Sending(o, x, y, z, r): five float32 little-endian, one datagram."""
        self._socket.sendto(protocol.encode_datagram(orientation_deg, x_mm, y_mm, z_mm, roughness), self.server)

    def send_wall(self, wall_yaw_rad: float, p_BaseContact_m, is_door: bool = False, roughness: float = 0.0,
                  snap_like_their_scene: bool = False, yaw_sign: float = 1.0) -> float:
        """A wall (our convention: yaw of its user-facing normal, base frame, m) as their scene
        sends it; snap_like_their_scene: first snapped to their seven samples (their avatar
        turns by the difference). Returns the orientation sent (degrees, without the door flag)."""
        o = protocol.orientation_deg(wall_yaw_rad, False, yaw_sign)
        if snap_like_their_scene:
            o = authors_snap_deg(o)
        x, y, z = (1000.0 * float(v) for v in p_BaseContact_m)
        self.send(o + (protocol.DOOR_FLAG_DEG if is_door else 0.0), x, y, z, roughness)
        return o

    def send_raw(self, data: bytes) -> None:
        self._socket.sendto(data, self.server)

    def receive_status(self, timeout_s: float = 2.0) -> protocol.BridgeStatus:
        """The next status datagram (other datagrams are skipped); socket.timeout if none comes."""
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise socket.timeout(f"no status datagram within {timeout_s} s")
            self._socket.settimeout(remaining)
            data, _ = self._socket.recvfrom(1024)
            if len(data) == protocol.STATUS_SIZE and data.startswith(protocol.STATUS_MAGIC):
                return protocol.decode_status(data)

    def close(self) -> None:
        self._socket.close()


__all__ = ["AUTHORS_SAMPLES_DEG", "UnityClient", "authors_snap_deg"]
