"""The control channel on real UDP sockets on loopback: the operator's publisher, a
render node's listener, late nodes, malformed and foreign datagrams, revision order, an
operator restart, and the datagram's size with Lucy's tables and two profiles."""

from __future__ import annotations

import json
import socket
import time
from dataclasses import replace

import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.delays import LiveDelays
from lucy_live.addon.core.lens import LensCalibration
from lucy_live.addon.core.methods import DriveTarget, RetargetMethod
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import Retargeter
from lucy_live.addon.program import control
from lucy_live.addon.program.control import (
    ControlError,
    ControlListener,
    ControlPublisher,
    ControlState,
)
from lucy_live.bridge.performers import open_performer
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from ...ports import free_udp_port

LOOPBACK = "127.0.0.1"
OTHER_LOOPBACK = "127.0.0.2"  # Linux answers the whole of 127/8
WAIT_S = 10.0


def wait_for(predicate, what: str, seconds: float = WAIT_S):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        result = predicate()
        if result:
            return result
        time.sleep(0.005)
    pytest.fail(f"gave up after {seconds} s waiting for {what}")


def _profile(height: float, seed: int) -> PerformerProfile:
    performer = open_performer(f"sim://calisthenics?height={height:.2f}&seed={seed}")
    return PerformerProfile.from_dict(performer.calibration())


@pytest.fixture(scope="module")
def two_performers() -> ControlState:
    """Lucy's default tables and two performers' profiles: a studio's real state."""
    lucy = Character.from_layout(LUCY_LAYOUT)
    anna, ben = _profile(1.70, 1), _profile(1.85, 2)
    return ControlState(
        tables={
            0: Retargeter(anna, lucy).tables.to_dict(),
            1: Retargeter(ben, lucy).tables.to_dict(),
        },
        tables_revisions={0: 3, 1: 0},
        profiles={0: anna.to_dict(), 1: ben.to_dict()},
        delays=LiveDelays(2.0, 3.0, 1.5),
        lens=json.loads(LensCalibration(sensor_width_mm=8.8).to_json()),
        method=RetargetMethod.TABLES,
        target=DriveTarget.IK,
    )


@pytest.fixture
def listener():
    made = []

    def make(**kw) -> ControlListener:
        kw.setdefault("address", LOOPBACK)
        made.append(ControlListener(0, **kw).start())
        return made[-1]

    yield make
    for one in made:
        one.close()


@pytest.fixture
def raw_sender():
    """``raw_sender(address="127.0.0.1")``: a plain UDP socket bound to ``address``."""
    made = []

    def make(address: str = LOOPBACK) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((address, 0))
        made.append(sock)
        return sock

    yield make
    for sock in made:
        sock.close()


def _datagram(state: ControlState, session="aaaa", seq=0, revision=1) -> bytes:
    return control.encode_message(session, seq, revision, control.state_json(state))


# --------------------------------------------------------------------------------------


def test_a_published_state_arrives_whole(two_performers, listener):
    node = listener(source=LOOPBACK)
    publisher = ControlPublisher(LOOPBACK, node.port)
    try:
        assert publisher.publish(two_performers)
        state = wait_for(node.latest, "the state")
    finally:
        publisher.close()
    assert state == two_performers
    assert state.profile_of(1).height == pytest.approx(1.85, abs=0.05)
    assert state.tables_of(0).to_dict() == two_performers.tables[0]
    assert state.lens_calibration().sensor_width_mm == 8.8
    assert state.delays == LiveDelays(2.0, 3.0, 1.5)
    stats = node.stats()
    assert (stats.received, stats.applied, stats.malformed, stats.foreign) == (1, 1, 0, 0)
    assert stats.revision == 1 and stats.session == publisher.session
    assert stats.seconds_since_last is not None and stats.seconds_since_last < WAIT_S


def test_a_change_is_sent_at_once_and_the_state_repeated_every_half_second(two_performers):
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind((LOOPBACK, 0))
    receiver.settimeout(5.0)
    publisher = ControlPublisher(LOOPBACK, receiver.getsockname()[1])
    try:
        assert publisher.publish(two_performers, now=100.0)
        assert not publisher.publish(two_performers, now=100.2)  # unchanged: nothing sent
        assert not publisher.poll(now=100.49)
        assert publisher.publish(two_performers, now=100.5)  # the repeat
        changed = replace(two_performers, delays=LiveDelays(4.0, 2.0, 2.0))
        assert publisher.publish(changed, now=100.6)  # a change: at once
        documents = [json.loads(receiver.recv(70_000)) for _ in range(3)]
    finally:
        publisher.close()
        receiver.close()
    assert [(d["seq"], d["revision"]) for d in documents] == [(0, 1), (1, 1), (2, 2)]
    assert {d["format"] for d in documents} == {"lucy-live.control"}
    assert {d["version"] for d in documents} == {1}
    assert documents[0]["state"] == documents[1]["state"] != documents[2]["state"]
    assert documents[2]["state"]["delays"] == {
        "body_frames": 4.0,
        "camera_frames": 2.0,
        "lens_frames": 2.0,
    }
    assert publisher.stats().sent == 3 and publisher.stats().revision == 2


def test_a_node_started_late_gets_the_current_state_within_the_repeat(two_performers):
    """The operator published long before; a node that starts now needs nothing else."""
    port_probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    port_probe.bind((LOOPBACK, 0))
    port = port_probe.getsockname()[1]
    port_probe.close()
    publisher = ControlPublisher(LOOPBACK, port)
    try:
        publisher.publish(two_performers)  # nobody listening yet: lost
        late = ControlListener(port, address=LOOPBACK, source=LOOPBACK).start()
        try:
            started = time.monotonic()
            while late.latest() is None and time.monotonic() - started < WAIT_S:
                publisher.publish(two_performers)  # the operator's tick, at 100 Hz
                time.sleep(0.01)
            waited = time.monotonic() - started
            assert late.latest() == two_performers
        finally:
            late.close()
    finally:
        publisher.close()
    assert waited <= control.REPEAT_S + 0.3, f"{waited:.2f} s"


def test_malformed_datagrams_are_counted_named_and_never_applied(
    two_performers, listener, raw_sender
):
    node = listener()
    sock = raw_sender()
    good = _datagram(two_performers)
    sock.sendto(good, (LOOPBACK, node.port))
    wait_for(node.latest, "the good state")
    document = json.loads(good)
    bad_delay = json.loads(good)
    bad_delay["state"]["delays"]["body_frames"] = "two"
    bad_delay["revision"] = 2
    bad_table = json.loads(good)
    rows = bad_table["state"]["tables"]["0"]["tables"]["tables"]["hand.L.x"]
    rows[0]["performer"], rows[1]["performer"] = rows[1]["performer"], rows[0]["performer"]
    bad_table["revision"] = 3
    bad_profile = json.loads(good)
    bad_profile["state"]["profiles"]["1"]["height"] = -1.0
    bad_profile["revision"] = 4
    bad_method = {**document, "revision": 5, "state": {**document["state"], "method": "magic"}}
    cases = [
        (b"\x00\x01 not json", "not a UTF-8 JSON control message"),
        (json.dumps({**document, "format": "lucy-live.frames"}).encode(), "format: expected"),
        (json.dumps({**document, "version": 2}).encode(), "version: expected 1, got 2"),
        (json.dumps({**document, "seq": "1"}).encode(), "seq: expected an integer"),
        (json.dumps(bad_delay).encode(), "state.delays.body_frames: expected a number"),
        (json.dumps(bad_table).encode(), "state.tables.0.tables: table 'hand.L.x' row"),
        (json.dumps(bad_profile).encode(), "state.profiles.1: profile.height"),
        (json.dumps(bad_method).encode(), "state.method: expected 'tables' or 'naive'"),
        (control.COMPRESSED_MAGIC + b"not zlib", "compressed control datagram: not zlib"),
        (b"[" * 30_000 + b"]" * 30_000, "JSON nested too deep"),
        (json.dumps([document]).encode(), "control message: expected an object, got list"),
    ]
    for i, (datagram, reason) in enumerate(cases, start=1):
        sock.sendto(datagram, (LOOPBACK, node.port))
        wait_for(lambda i=i: node.stats().malformed == i, f"malformed case {i}")
        assert reason in node.stats().last_reason, (reason, node.stats().last_reason)
    stats = node.stats()
    assert stats.malformed == len(cases) and stats.applied == 1 and stats.revision == 1
    assert node.latest() == two_performers  # none of them was applied
    assert "malformed (last: " in stats.describe()


def test_a_foreign_source_is_counted_and_never_applied(two_performers, listener, raw_sender):
    node = listener(address="", source=LOOPBACK)
    intruder = raw_sender(OTHER_LOOPBACK)
    intruder.sendto(_datagram(two_performers, session="bbbb"), (LOOPBACK, node.port))
    wait_for(lambda: node.stats().foreign == 1, "the foreign datagram counted")
    assert node.latest() is None
    assert node.stats().last_foreign.startswith(OTHER_LOOPBACK + ":")
    operator = raw_sender(LOOPBACK)
    operator.sendto(_datagram(two_performers), (LOOPBACK, node.port))
    wait_for(node.latest, "the operator's state")
    assert node.stats().session == "aaaa" and "1 from a foreign source" in node.stats().describe()


def test_a_source_with_a_port_refuses_another_port_of_the_same_host(
    two_performers, listener, raw_sender
):
    operator = raw_sender()
    other = raw_sender()
    node = listener(source=f"{LOOPBACK}:{operator.getsockname()[1]}")
    other.sendto(_datagram(two_performers, session="other"), (LOOPBACK, node.port))
    wait_for(lambda: node.stats().foreign == 1, "the other port counted foreign")
    operator.sendto(_datagram(two_performers), (LOOPBACK, node.port))
    state = wait_for(node.latest, "the operator's state")
    assert state == two_performers and node.stats().foreign == 1


def test_the_publishers_fixed_source_port_is_what_a_node_names(two_performers, listener):
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind((LOOPBACK, 0))
    source_port = probe.getsockname()[1]
    probe.close()
    node = listener(source=f"{LOOPBACK}:{source_port}")
    publisher = ControlPublisher(LOOPBACK, node.port, source_port=source_port)
    try:
        assert publisher.source[1] == source_port
        publisher.publish(two_performers)
        assert wait_for(node.latest, "the state") == two_performers
    finally:
        publisher.close()


def test_revisions_never_go_back_within_a_session_and_a_restart_starts_afresh(
    two_performers, listener, raw_sender
):
    node = listener()
    sock = raw_sender()
    later = replace(two_performers, method=RetargetMethod.NAIVE)

    def send_and_wait(datagram: bytes, received: int) -> None:
        sock.sendto(datagram, (LOOPBACK, node.port))
        wait_for(lambda: node.stats().received == received, f"datagram {received}")

    send_and_wait(_datagram(two_performers, "first", 0, 5), 1)
    send_and_wait(_datagram(later, "first", 1, 6), 2)
    assert node.latest() == later
    send_and_wait(_datagram(two_performers, "first", 2, 4), 3)  # went back
    assert node.latest() == later
    assert node.stats().last_reason.startswith("revision: 4 after 6 within session first")
    send_and_wait(_datagram(two_performers, "first", 3, 6), 4)  # revision 6, other state
    assert "state: differs from revision 6's" in node.stats().last_reason
    send_and_wait(_datagram(later, "first", 4, 6), 5)  # a true repeat
    assert node.stats().repeated == 1 and node.stats().malformed == 2
    # The operator restarted: a new session id, its revisions from 1 again.
    send_and_wait(_datagram(two_performers, "second", 0, 1), 6)
    stats = node.stats()
    assert node.latest() == two_performers
    assert (stats.session, stats.revision, stats.sessions, stats.applied) == ("second", 1, 2, 3)


def test_lucys_tables_and_two_profiles_fit_one_plain_datagram(two_performers):
    datagram = _datagram(two_performers)
    assert datagram.startswith(b"{")  # plain JSON
    assert len(datagram) < control.MAX_PLAIN_BYTES
    assert control.decode_message(datagram).state == two_performers


def test_a_large_studio_is_compressed_and_an_impossible_one_refused(two_performers):
    # Twelve performers: over the plain limit, so compressed (and decoded back).
    many = ControlState(
        tables={p: two_performers.tables[p % 2] for p in range(12)},
        profiles={p: two_performers.profiles[p % 2] for p in range(12)},
    )
    datagram = _datagram(many)
    assert datagram.startswith(control.COMPRESSED_MAGIC)
    assert len(datagram) <= control.MAX_DATAGRAM_BYTES
    assert control.decode_message(datagram).state == many
    # Profiles of incompressible noise: no datagram holds them; publish says so.
    import random

    noise = random.Random(1)
    padded = {
        p: {**two_performers.profiles[0], "notes": f"{noise.getrandbits(8 * 6000):x}"}
        for p in range(12)
    }
    huge = replace(two_performers, profiles=padded)
    publisher = ControlPublisher(LOOPBACK, 9)
    try:
        with pytest.raises(ControlError, match=r"does not fit a UDP datagram of 65507 bytes"):
            publisher.publish(huge)
        assert publisher.revision == 0 and publisher.stats().sent == 0
    finally:
        publisher.close()


def test_publishing_an_unchanged_state_is_cheap(two_performers):
    """The operator's tick calls publish every frame: an unchanged state costs one
    comparison (identical dicts compare by identity), measured here."""
    publisher = ControlPublisher(LOOPBACK, 9, repeat_s=1e9)
    try:
        publisher.publish(two_performers)
        same = replace(two_performers)  # a new state object holding the same dicts
        count = 2000
        started = time.perf_counter()
        for _ in range(count):
            publisher.publish(same)
        per_call_us = (time.perf_counter() - started) / count * 1e6
    finally:
        publisher.close()
    assert publisher.stats().sent == 1
    assert per_call_us < 100, f"{per_call_us:.1f} us per publish"


def test_a_multicast_group_carries_the_state_to_two_nodes(two_performers):
    group = "239.255.76.77"
    port = free_udp_port()
    nodes = []
    try:
        for _ in range(2):
            nodes.append(ControlListener(port, multicast_group=group).start())
    except ControlError as error:
        for node in nodes:
            node.close()
        pytest.skip(f"no multicast on this machine's loopback: {error}")
    publisher = ControlPublisher(group, port)
    try:
        started = time.monotonic()
        while not all(n.latest() for n in nodes) and time.monotonic() - started < WAIT_S:
            publisher.publish(two_performers)
            time.sleep(0.01)
        assert [n.latest() == two_performers for n in nodes] == [True, True]
    finally:
        publisher.close()
        for node in nodes:
            node.close()


def test_bad_sources_and_ports_are_named():
    with pytest.raises(ControlError, match=r"control source '127.0.0.1:0x'"):
        ControlListener(0, source="127.0.0.1:0x")
    with pytest.raises(ControlError, match=r"cannot resolve 'no-such-host.invalid'"):
        ControlListener(0, source="no-such-host.invalid")
    with pytest.raises(ControlError, match=r"is not a multicast address"):
        ControlListener(0, multicast_group="10.0.0.1")
    first = ControlListener(0, address=LOOPBACK).start()
    try:
        with pytest.raises(ControlError, match=rf"cannot listen on {LOOPBACK}:{first.port}"):
            ControlListener(first.port, address=LOOPBACK).start()
    finally:
        first.close()
