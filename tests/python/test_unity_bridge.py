"""The Unity bridge (hwall_py.bridge): the authors' protocol, the translation into targets with
the controller's own rules, and the UDP server driven by the reference client."""

from __future__ import annotations

import math
import os
import random
import socket
import struct
import threading
import time

import numpy as np
import pytest
import yaml

from hwall_py.bridge import protocol
from hwall_py.bridge.client import AUTHORS_SAMPLES_DEG, UnityClient, authors_snap_deg
from hwall_py.bridge.controller_rules import controller_fields, controller_validator
from hwall_py.bridge.malformed import malformed
from hwall_py.bridge.protocol import Rejection
from hwall_py.bridge.server import BridgeServer
from hwall_py.bridge.translator import (KIND_DOOR, KIND_NONE, KIND_STATIC_WALL, BridgeConfig, ControllerView,
                                        Translator)
from hwall_py.maps.reachability import ReachabilityMap

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MAP = os.path.join(ROOT, "maps", "iiwa7_board_roll_fixed.hwmap")
CONTROLLER_YAML = os.path.join(ROOT, "launch_ros1", "config", "controller.yaml")
CLIENT = ("127.0.0.1", 40000)
# A point the shipped map reaches for yaws 0 and +-15 deg (boundary distance > 0.2 m).
REACHABLE_MM = (800.0, 0.0, 500.0)


@pytest.fixture(scope="module")
def validator():
    with open(CONTROLLER_YAML) as f:
        return controller_validator(yaml.safe_load(f), MAP)


def greeted(validator, **config) -> Translator:
    t = Translator(validator, BridgeConfig(**config))
    assert t.handle(protocol.GREETING, CLIENT, 0.0).reply == protocol.REPLY
    return t


# ---- protocol ----------------------------------------------------------------------------


def test_datagram_is_their_bytes():
    # BitConverter.GetBytes(float) on x86 is IEEE float32 little-endian; five of them.
    data = protocol.encode_datagram(195.0, 800.0, -100.5, 500.25, 0.0)
    assert data == struct.pack("<fffff", 195.0, 800.0, -100.5, 500.25, 0.0)
    assert len(data) == 20
    assert protocol.GREETING == "Hello! I'm Unity, client.".encode("ascii")
    d = protocol.decode_datagram(data)
    assert (d.orientation_deg, d.x_mm, d.y_mm, d.z_mm, d.roughness) == (195.0, 800.0, -100.5, 500.25, 0.0)


def test_orientation_convention():
    w = protocol.to_wall(protocol.decode_datagram(protocol.encode_datagram(135.0, 1000.0, -2000.0, 300.0)))
    assert not w.is_door and w.wall_yaw_rad == pytest.approx(math.radians(-45.0))
    assert w.p_BaseContact_m == pytest.approx((1.0, -2.0, 0.3))
    w = protocol.to_wall(protocol.decode_datagram(protocol.encode_datagram(600.0 + 225.0, 0.0, 0.0, 0.0)))
    assert w.is_door and w.wall_yaw_rad == pytest.approx(math.radians(45.0))
    w = protocol.to_wall(protocol.decode_datagram(protocol.encode_datagram(150.0, 0, 0, 0)), yaw_sign=-1.0)
    assert w.wall_yaw_rad == pytest.approx(math.radians(30.0))
    for yaw_deg in (-45.0, -20.0, 0.0, 33.0):
        for door in (False, True):
            o = protocol.orientation_deg(math.radians(yaw_deg), door)
            back = protocol.to_wall(protocol.UnityDatagram(o, 0, 0, 0, 0))
            assert back.is_door == door and math.degrees(back.wall_yaw_rad) == pytest.approx(yaw_deg)
    assert AUTHORS_SAMPLES_DEG == (135.0, 150.0, 165.0, 180.0, 195.0, 210.0, 225.0)
    assert authors_snap_deg(171.0) == 165.0 and authors_snap_deg(172.5) == 165.0 and authors_snap_deg(173.0) == 180.0


@pytest.mark.parametrize("data, reason, words", [
    (b"", Rejection.SIZE, "0 bytes"),
    (protocol.encode_datagram(180, 0, 0, 0)[:19], Rejection.SIZE, "19 bytes"),
    (protocol.encode_datagram(180, 0, 0, 0) + b"\0", Rejection.SIZE, "21 bytes"),
    (protocol.encode_datagram(math.nan, 0, 0, 0), Rejection.NOT_FINITE, "orientation is nan"),
    (protocol.encode_datagram(180, 0, math.inf, 0), Rejection.NOT_FINITE, "y is inf"),
    (protocol.encode_datagram(180, 0, 0, 0, -math.inf), Rejection.NOT_FINITE, "roughness is -inf"),
    (protocol.encode_datagram(-180, 0, 0, 0), Rejection.ORIENTATION, "compliance flag"),
    (protocol.encode_datagram(500.0 - 180.0, 0, 0, 0), Rejection.ORIENTATION, "outside [90, 270]"),
    (protocol.encode_datagram(90.0 - 0.01, 0, 0, 0), Rejection.ORIENTATION, "door: +600"),
    (protocol.encode_datagram(180, 10_001.0, 0, 0), Rejection.POSITION, "x 10001 mm"),
    (protocol.encode_datagram(180, 0, 0, -3e38), Rejection.POSITION, "z -3e+38 mm"),
    (protocol.encode_datagram(180, 0, 0, 0, -1.0), Rejection.ROUGHNESS, "roughness -1"),
])
def test_decode_rejects(data, reason, words):
    e = protocol.decode_datagram(data)
    assert isinstance(e, protocol.DecodeError) and e.reason == reason
    assert words in e.message


def test_status_datagram_round_trip():
    s = protocol.BridgeStatus(mode=3, flags=protocol.FLAG_REACHABLE | protocol.FLAG_IN_CONTACT, sample_index=4,
                              target_id=7, seq=99, redirection_deg=-5.0, door_angle_deg=12.5, normal_force_n=8.25,
                              rejected=3)
    data = protocol.encode_status(s)
    assert len(data) == protocol.STATUS_SIZE == 32 and data[:4] == b"HWST"
    assert protocol.decode_status(data) == s
    # Never fails to encode: out-of-type values are clamped, non-finite floats become NaN.
    odd = protocol.decode_status(protocol.encode_status(protocol.BridgeStatus(mode=999, sample_index=-7,
                                                                              target_id=-1, normal_force_n=math.inf)))
    assert odd.mode == 255 and odd.sample_index == -1 and odd.target_id == 0 and math.isnan(odd.normal_force_n)
    with pytest.raises(ValueError, match="32 bytes"):
        protocol.decode_status(protocol.REPLY)


# ---- the controller's rules ----------------------------------------------------------------


def test_controller_fields_are_the_controllers(validator):
    with open(CONTROLLER_YAML) as f:
        params = yaml.safe_load(f)
    fields = controller_fields(params)
    assert "status_rate_hz" not in fields and "urdf_path" not in fields  # the node's own keys
    assert fields["max_target_distance_m"] == params["max_target_distance_m"]
    assert validator.max_target_distance_m == pytest.approx(params["max_target_distance_m"])
    assert math.degrees(validator.redirection_bound_rad) == pytest.approx(7.5)
    with pytest.raises(ValueError, match="max_target_distance_m"):
        controller_validator({"max_target_distance_m": -1.0}, MAP)


# ---- translator: handshake, walls, doors, snapping ------------------------------------------


def test_handshake_first(validator):
    t = Translator(validator)
    wall = protocol.encode_datagram(180.0, *REACHABLE_MM)
    out = t.handle(wall, CLIENT, 0.0)
    assert out.rejection == Rejection.NOT_GREETED and out.target is None
    assert t.handle(protocol.GREETING, CLIENT, 0.0).reply == protocol.REPLY
    assert t.client == CLIENT
    assert t.handle(wall, CLIENT, 0.01).target is not None
    # Another sender, not greeted: refused; once it greets it is the client (the last greeter).
    other = ("127.0.0.1", 40001)
    assert t.handle(wall, other, 0.02).rejection == Rejection.NOT_GREETED
    assert t.handle(b"Hello! I'm Unity.", other, 0.03).reply == protocol.REPLY  # an older variant's text
    assert t.handle(wall, other, 0.04).target is not None
    assert t.handle(wall, CLIENT, 0.05).rejection == Rejection.NOT_GREETED


def test_static_walls_at_their_samples(validator):
    m = ReachabilityMap.load(MAP)
    t = greeted(validator)
    ids = set()
    for k, o in enumerate(AUTHORS_SAMPLES_DEG):
        out = t.handle(protocol.encode_datagram(o, *REACHABLE_MM), CLIENT, 0.01 * (k + 1))
        target = out.target
        assert target is not None, out.message
        assert target.kind == KIND_STATIC_WALL
        assert math.degrees(target.wall_yaw_rad) == pytest.approx(o - 180.0, abs=1e-4)
        assert target.sample_index == k  # the map's samples are -45..45 deg, as theirs
        assert target.redirection_rad == pytest.approx(0.0, abs=1e-6)
        assert target.p_BaseContact_m == pytest.approx(tuple(v / 1000 for v in REACHABLE_MM))
        expected = bool(m.reachable(math.radians(o - 180.0), np.array([REACHABLE_MM]) / 1000.0)[0])
        assert target.map_reachable == expected
        ids.add(target.target_id)
    assert len(ids) == 7  # each orientation is another wall


def test_snapping_to_the_maps_nearest_sample(validator):
    m = ReachabilityMap.load(MAP)
    t = greeted(validator)
    for k, o in enumerate((160.0, 187.4, 187.6, 131.0, 229.0)):
        target = t.handle(protocol.encode_datagram(o, *REACHABLE_MM), CLIENT, 0.01 * (k + 1)).target
        snap = m.snap(math.radians(o - 180.0))
        assert target.sample_index == snap.sample_index
        assert target.redirection_rad == pytest.approx(snap.redirection_rad, abs=1e-6)
    # 160 deg: yaw -20 deg snaps to -15 (sample 2), the avatar turns by +5 deg.
    target = t.handle(protocol.encode_datagram(160.0, *REACHABLE_MM), CLIENT, 1.0).target
    assert target.sample_index == 2 and math.degrees(target.redirection_rad) == pytest.approx(5.0, abs=1e-4)


def test_same_wall_same_id_other_wall_new_id(validator):
    t = greeted(validator)
    a = t.handle(protocol.encode_datagram(180.0, 800.0, 0.0, 500.0), CLIENT, 0.01).target
    b = t.handle(protocol.encode_datagram(180.0, 810.0, 120.0, 450.0), CLIENT, 0.02).target  # along the wall
    assert b.target_id == a.target_id and b.p_BaseContact_m == pytest.approx((0.81, 0.12, 0.45))
    c = t.handle(protocol.encode_datagram(180.0, 900.0, 0.0, 500.0), CLIENT, 0.03).target  # plane 10 cm away
    assert c.target_id != b.target_id
    d = t.handle(protocol.encode_datagram(195.0, 900.0, 0.0, 500.0), CLIENT, 0.04).target  # turned
    assert d.target_id != c.target_id
    e = t.handle(protocol.encode_datagram(795.0, 900.0, 0.0, 500.0), CLIENT, 0.05).target  # now a door
    assert e.target_id != d.target_id and e.kind == KIND_DOOR
    # Silence: NONE after silence_timeout_s; the same wall afterwards is a new touch (new id).
    assert t.current_target(0.05 + 0.1).kind == KIND_DOOR
    assert t.current_target(0.05 + 0.25).kind == KIND_NONE
    f = t.handle(protocol.encode_datagram(795.0, 900.0, 0.0, 500.0), CLIENT, 0.4).target
    assert f.kind == KIND_DOOR and f.target_id != e.target_id


def test_door(validator):
    t = greeted(validator, door_hinge_offset_m=-0.35, door_width_m=0.8, door_stiffness_n_per_m=150.0,
                door_damping_n_s_per_m=10.0)
    first = t.handle(protocol.encode_datagram(600.0 + 180.0, 850.0, 100.0, 500.0), CLIENT, 0.01).target
    assert first.kind == KIND_DOOR and first.sample_index == 3
    # Yaw 0: t = (0, 1, 0); the hinge 0.35 m to the user's left (-t) at the contact's height.
    assert first.p_BaseHinge_m == pytest.approx((0.85, -0.25, 0.5))
    assert (first.door_width_m, first.door_stiffness_n_per_m, first.door_damping_n_s_per_m) == (0.8, 150.0, 10.0)
    # The contact moves on the leaf (the palm's height): the hinge stays where the door is.
    moved = t.handle(protocol.encode_datagram(600.0 + 180.0, 850.0, 120.0, 600.0), CLIENT, 0.02).target
    assert moved.target_id == first.target_id and moved.p_BaseHinge_m == first.p_BaseHinge_m
    # A turned door: the hinge lies along the sample's plane.
    turned = t.handle(protocol.encode_datagram(600.0 + 210.0, 800.0, 0.0, 500.0), CLIENT, 0.03).target
    g = math.radians(30.0)
    assert turned.p_BaseHinge_m == pytest.approx((0.8 + 0.35 * math.sin(g), -0.35 * math.cos(g), 0.5))
    # A door the controller would refuse (stiffer than door_max_stiffness_N_per_m) is no target.
    stiff = greeted(validator, door_stiffness_n_per_m=1e6)
    out = stiff.handle(protocol.encode_datagram(780.0, 850.0, 100.0, 500.0), CLIENT, 0.01)
    assert out.rejection == Rejection.CONTROLLER_RULE and "door_stiffness_N_per_m" in out.message
    with pytest.raises(ValueError, match="door_hinge_offset_m"):
        BridgeConfig(door_hinge_offset_m=0.9, door_width_m=0.8).check()


@pytest.mark.parametrize("datagram, words", [
    (protocol.encode_datagram(180.0 + 60.0, *REACHABLE_MM), "redirection bound"),  # 15 deg beyond 45
    (protocol.encode_datagram(180.0, 1300.0, 0.0, 500.0), "outside the map's grid"),  # d 1.3 m > 1.209
    (protocol.encode_datagram(180.0, 1000.0, 1000.0, 1000.0), "max_target_distance_m"),  # 1.73 m
])
def test_controller_rules_refuse(validator, datagram, words):
    t = greeted(validator)
    out = t.handle(datagram, CLIENT, 0.01)
    assert out.target is None and out.rejection == Rejection.CONTROLLER_RULE
    assert words in out.message
    assert t.current_target(0.01).kind == KIND_NONE


def test_unreachable_is_a_target(validator):
    # In the grid but not reachable: the controller's mode says UNREACHABLE; the bridge flags it.
    t = greeted(validator)
    target = t.handle(protocol.encode_datagram(180.0, 600.0, 0.0, 300.0), CLIENT, 0.01).target
    assert target is not None and not target.map_reachable
    status = t.status(None, 1, 0.01)
    assert status.flags & protocol.FLAG_TARGET_ACTIVE and not status.flags & protocol.FLAG_MAP_OK


def test_rate_flood(validator):
    t = greeted(validator, max_rate_hz=200.0, rate_burst=20)
    wall = protocol.encode_datagram(180.0, *REACHABLE_MM)
    # 1000 datagrams at one instant: the burst passes, the rest is refused, none is a target.
    outs = [t.handle(wall, CLIENT, 1.0) for _ in range(1000)]
    assert sum(o.target is not None for o in outs) == 20
    assert t.rejected[Rejection.RATE] == 980
    assert all(o.target is None for o in outs if o.rejection == Rejection.RATE)
    # Unity's 100 Hz afterwards: every one passes.
    outs = [t.handle(wall, CLIENT, 2.0 + 0.01 * k) for k in range(500)]
    assert all(o.target is not None for o in outs)


def test_rejections_logged_at_a_limited_rate(validator):
    lines = []
    t = Translator(validator, BridgeConfig(log_interval_s=5.0), log=lines.append)
    t.handle(protocol.GREETING, CLIENT, 0.0)
    for k in range(1000):  # 10 s of bad datagrams at 100 Hz
        t.handle(b"x" * 7, CLIENT, 0.01 * k)
    size_lines = [line for line in lines if "(size)" in line]
    assert len(size_lines) == 2  # at 0 s and at 5 s
    assert size_lines[1].startswith("rejected 500 datagram(s) (size)")
    assert t.rejected[Rejection.SIZE] == 1000


def test_malformed_never_targets(validator):
    t = greeted(validator, max_rate_hz=1e9, rate_burst=10**9)
    rng = random.Random(15)
    counts = {}
    for k, (data, reason) in enumerate(malformed(rng, 20_000)):
        out = t.handle(data, CLIENT, 0.001 * k)
        assert out.target is None, (data.hex(), out)
        assert out.rejection == reason, (data.hex(), out.rejection, reason, out.message)
        counts[reason] = counts.get(reason, 0) + 1
    assert set(counts) == set(Rejection) - {Rejection.NOT_GREETED, Rejection.RATE}
    assert t.accepted == 0 and t.current_target(20.0).kind == KIND_NONE


def test_status_from_the_controller(validator):
    t = greeted(validator)
    assert t.status(None, 1, 0.0).mode == protocol.NO_STATUS
    t.handle(protocol.encode_datagram(165.0, *REACHABLE_MM), CLIENT, 0.01)
    view = ControllerView(mode=2, reachable=True, in_contact=True, fault=False, door_angle_rad=0.0,
                          normal_force_n=9.5)
    s = t.status(view, 7, 0.02)
    assert (s.mode, s.seq, s.sample_index, s.normal_force_n) == (2, 7, 2, 9.5)
    assert s.flags == protocol.FLAG_REACHABLE | protocol.FLAG_IN_CONTACT | protocol.FLAG_MAP_OK | protocol.FLAG_TARGET_ACTIVE
    door = ControllerView(mode=3, reachable=True, in_contact=True, fault=True, door_angle_rad=math.radians(12.0),
                          normal_force_n=3.0)
    s = t.status(door, 8, 0.03)
    assert s.door_angle_deg == pytest.approx(12.0) and s.flags & protocol.FLAG_FAULT


# ---- the server with the reference client over UDP -------------------------------------------


@pytest.fixture
def server(validator):
    targets = []
    logs = []
    translator = Translator(validator, BridgeConfig())
    srv = BridgeServer(translator, "127.0.0.1", 0, on_target=targets.append, log=logs.append)
    thread = threading.Thread(target=srv.serve, daemon=True)
    thread.start()
    yield srv, targets, logs
    srv.close()
    thread.join(timeout=2.0)
    assert not thread.is_alive()


def wait_for(predicate, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def test_server_with_reference_client(server):
    srv, targets, _ = server
    assert srv.address[0] == "127.0.0.1"
    with UnityClient(srv.address) as client:
        assert client.connect() == protocol.REPLY.decode()
        sent = client.send_wall(math.radians(-20.0), (0.8, 0.05, 0.5), snap_like_their_scene=True)
        assert sent == 165.0  # their scene snaps -20 deg (160) to 165
        client.send_wall(math.radians(-20.0), (0.8, 0.05, 0.5))  # unsnapped: the bridge snaps
        client.send_wall(0.0, (0.85, 0.1, 0.5), is_door=True)
        assert wait_for(lambda: len(targets) == 3)
        assert [t.kind for t in targets] == [KIND_STATIC_WALL, KIND_STATIC_WALL, KIND_DOOR]
        assert targets[0].redirection_rad == pytest.approx(0.0, abs=1e-6)
        assert math.degrees(targets[1].redirection_rad) == pytest.approx(5.0, abs=1e-4)
        assert targets[0].sample_index == targets[1].sample_index == 2
        assert srv.send_status(srv.translator.status(None, 1, time.monotonic()))
        status = client.receive_status()
        assert status.seq == 1 and status.target_id == targets[2].target_id and status.mode == protocol.NO_STATUS


def test_server_survives_garbage_and_strangers(server):
    srv, targets, _ = server
    rng = random.Random(7)
    with UnityClient(srv.address) as client, UnityClient(srv.address) as stranger:
        client.connect()
        n = 3000
        for k, (data, _) in enumerate(malformed(rng, n)):
            client.send_raw(data)
            if k % 200 == 0:  # keep below the socket's buffer
                time.sleep(0.002)
        stranger.send(180.0, *REACHABLE_MM)  # valid, but never greeted
        assert wait_for(lambda: srv.received >= n + 2)
        assert srv.internal_errors == 0 and targets == []
        # Still serving: Unity's stream gets through once the rate's tokens (spent on the
        # garbage too: the rate is checked first) are back.
        def streamed():
            client.send(180.0, *REACHABLE_MM)
            time.sleep(0.01)
            return len(targets) >= 1
        assert wait_for(streamed)
    assert srv.translator.rejected[Rejection.NOT_GREETED] == 1


def test_server_binds_localhost_by_default(validator):
    srv = BridgeServer(Translator(validator))
    try:
        assert srv.address[0] == "127.0.0.1"
    finally:
        srv.close()
    with pytest.raises(OSError, match="cannot bind UDP"):
        busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        busy.bind(("127.0.0.1", 0))
        try:
            BridgeServer(Translator(validator), "127.0.0.1", busy.getsockname()[1])
        finally:
            busy.close()
