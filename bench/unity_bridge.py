"""The Unity bridge's throughput and its garbage handling (issue 15), on the shipped map and
launch_ros1/config/controller.yaml (the controller's rules), over real UDP on 127.0.0.1.

Prints:
  bridge_datagrams_per_s     valid datagrams the server received, judged (decode, the
                             controller's validateTarget) and turned into targets per second,
                             sustained while a sender process floods it (rate limit off;
                             the ROS publish is not included: the node adds it)
  bridge_translate_per_s     the same judging without the socket (Translator.handle alone)
  bridge_garbage_datagrams   malformed datagrams the server received (of 100,000 sent, paced)
  bridge_garbage_crashes     exceptions while handling them, plus 1 if the server thread died
  bridge_garbage_targets     targets made from them (goal 0)
  bridge_garbage_misjudged   rejections for another reason than the datagram's label
The machine is shared by other jobs: the rates are of this run's load.
"""

from __future__ import annotations

import multiprocessing
import os
import random
import sys
import threading
import time

import yaml

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, ROOT)

from hwall_py.bridge import protocol  # noqa: E402
from hwall_py.bridge.client import AUTHORS_SAMPLES_DEG, UnityClient  # noqa: E402
from hwall_py.bridge.controller_rules import controller_validator  # noqa: E402
from hwall_py.bridge.malformed import malformed  # noqa: E402
from hwall_py.bridge.server import BridgeServer  # noqa: E402
from hwall_py.bridge.translator import BridgeConfig, Translator  # noqa: E402

MAP = os.path.join(ROOT, "maps", "iiwa7_board_roll_fixed.hwmap")
CONTROLLER_YAML = os.path.join(ROOT, "launch_ros1", "config", "controller.yaml")
FLOOD_DATAGRAMS = 200_000
GARBAGE_DATAGRAMS = 100_000
NO_RATE_LIMIT = BridgeConfig(max_rate_hz=1e12, rate_burst=10**12)


def valid_datagrams(n: int) -> list[bytes]:
    """Walls and doors at their seven orientations, at points in front of the robot."""
    rng = random.Random(1)
    out = []
    for k in range(n):
        o = AUTHORS_SAMPLES_DEG[k % 7] + (protocol.DOOR_FLAG_DEG if k % 5 == 0 else 0.0)
        out.append(protocol.encode_datagram(o, rng.uniform(700, 900), rng.uniform(-200, 200), rng.uniform(300, 700)))
    return out


def flood(address, n: int, ready) -> None:
    """Sender process: greet, then n valid datagrams as fast as the socket takes them."""
    data = valid_datagrams(1000)
    with UnityClient(address) as client:
        client.connect()
        ready.set()
        for k in range(n):
            client.send_raw(data[k % len(data)])


def run_server(translator: Translator):
    targets = [0]

    def count(_target):
        targets[0] += 1

    server = BridgeServer(translator, "127.0.0.1", 0, on_target=count, receive_buffer_bytes=8 << 20)
    thread = threading.Thread(target=server.serve, daemon=True)
    thread.start()
    return server, thread, targets


def wait_quiet(server: BridgeServer, quiet_s: float = 0.5) -> None:
    last = -1
    while server.received != last:
        last = server.received
        time.sleep(quiet_s)


def main() -> int:
    with open(CONTROLLER_YAML) as f:
        validator = controller_validator(yaml.safe_load(f), MAP)

    # 1. Judging alone.
    translator = Translator(validator, NO_RATE_LIMIT)
    translator.handle(protocol.GREETING, ("127.0.0.1", 1), 0.0)
    data = valid_datagrams(1000)
    n = 100_000
    start = time.perf_counter()
    made = sum(translator.handle(data[k % 1000], ("127.0.0.1", 1), 1e-5 * k).target is not None for k in range(n))
    translate_per_s = n / (time.perf_counter() - start)
    if made != n:
        print(f"error: {n - made} valid datagrams were refused: {dict(translator.rejected)}", file=sys.stderr)
        return 1

    # 2. Over UDP, a sender process flooding the server.
    translator = Translator(validator, NO_RATE_LIMIT)
    server, thread, targets = run_server(translator)
    ctx = multiprocessing.get_context("spawn")
    ready = ctx.Event()
    sender = ctx.Process(target=flood, args=(server.address, FLOOD_DATAGRAMS, ready))
    sender.start()
    ready.wait(30.0)
    while server.received < 2:  # the greeting and the first datagram
        time.sleep(0.001)
    first_count, first_t = server.received, server.last_received_s
    sender.join()
    wait_quiet(server, 0.2)
    received = server.received - first_count
    elapsed = server.last_received_s - first_t
    datagrams_per_s = received / elapsed
    flood_errors = server.internal_errors
    flood_targets = targets[0]
    server.close()
    thread.join(timeout=2.0)

    # 3. Garbage from a greeted client and a stranger, paced so that the kernel keeps each one.
    translator = Translator(validator, NO_RATE_LIMIT)
    server, thread, targets = run_server(translator)
    rng = random.Random(15)
    labels = []
    with UnityClient(server.address) as client, UnityClient(server.address) as stranger:
        client.connect()
        base = server.received
        for k, (datagram, reason) in enumerate(malformed(rng, GARBAGE_DATAGRAMS)):
            (stranger if k % 50 == 49 else client).send_raw(datagram)
            labels.append(protocol.Rejection.NOT_GREETED if k % 50 == 49 else reason)
            if k % 50 == 0:
                time.sleep(0.0005)
        wait_quiet(server)
    garbage_received = server.received - base
    alive = thread.is_alive()
    crashes = server.internal_errors + (0 if alive else 1)
    expected = {r: labels.count(r) for r in set(labels)}
    misjudged = sum(abs(translator.rejected.get(r, 0) - c) for r, c in expected.items())
    server.close()
    thread.join(timeout=2.0)

    print(f"bridge_datagrams_per_s: {datagrams_per_s:.0f}  (received {received} of {FLOOD_DATAGRAMS} sent, "
          f"{flood_targets} targets; internal errors {flood_errors}; goal >= 10000)")
    print(f"bridge_translate_per_s: {translate_per_s:.0f}")
    print(f"bridge_garbage_datagrams: {garbage_received}  (of {GARBAGE_DATAGRAMS} sent)")
    print(f"bridge_garbage_crashes: {crashes}  (goal 0)")
    print(f"bridge_garbage_targets: {targets[0]}  (goal 0)")
    print(f"bridge_garbage_misjudged: {misjudged}")
    print(f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (other jobs share the machine)")
    print("rejected by reason: " + ", ".join(f"{r.value} {n}" for r, n in sorted(translator.rejected.items(),
                                                                              key=lambda i: i[0].value)))
    return 0 if crashes == 0 and targets[0] == 0 and garbage_received == GARBAGE_DATAGRAMS else 1


if __name__ == "__main__":
    sys.exit(main())
