"""Fault injection on the add-on's receive side (issue 21, add-on-side gates): absurd
frames with a valid CRC, one datagram whose numbers and times jump beyond plausibility,
and forged status datagrams, each sent over a real socket to the real receiver."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import pytest

from lucy_live.addon.live import BridgeStatusListener, LiveReceiver
from lucy_live.addon.live.bridge_status import STATUS_FORMAT, cast_of
from lucy_live.bridge.performers import open_performer
from lucy_live.common import plausibility, take, wire

from ...ports import free_udp_port
from .helpers import FRAME_SPACING_NS, LOOPBACK, make_frame, wait_for

INT64_MAX = 2**63 - 1
FORGER = "127.0.0.2"  # another host as far as the listener can tell: all of 127/8 is loopback


@pytest.fixture
def receiver():
    live = LiveReceiver(0).start()
    yield live
    live.stop()


def test_absurd_frames_with_a_valid_crc_never_reach_the_ring_or_the_take(
    receiver, sender_to, tmp_path
):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    receiver.start_recording(tmp_path / "live.take")
    for k in range(30):
        frame = make_frame(k, base + k * FRAME_SPACING_NS, x=0.1)
        if k % 3 == 1:
            frame.positions[2] = (1e30, 0.0, 1.0)
        elif k % 3 == 2:
            frame.orientations[4] = (50.0, 0.0, 0.0, 0.0)
            frame.strain[0] = 1e30
        sender.send(wire.encode(frame))
    wait_for(lambda: receiver.stats().malformed + receiver.stats().received >= 30, "30 frames")
    stats = receiver.stats()
    assert stats.malformed == 20 and stats.in_order == 10
    held = receiver.newest_of(0)
    assert np.abs(held.positions).max() < plausibility.STUDIO_VOLUME_M
    sample = receiver.sample_at(base + 14 * FRAME_SPACING_NS)
    assert np.abs(sample.positions).max() < plausibility.STUDIO_VOLUME_M
    summary = receiver.stop_recording()
    assert summary.frames == 10
    recorded = take.load(summary.path)
    assert [f.sequence for f in recorded.frames] == list(range(0, 30, 3))


def test_one_datagram_far_ahead_in_number_and_time_does_not_freeze_the_session(
    receiver, sender_to, tmp_path
):
    """Sequence N + 2^31 - 1 and capture/sent times of INT64_MAX: before the gate every
    real frame after it counted as too old and recording stopped."""
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    receiver.start_recording(tmp_path / "live.take")
    for k in range(20):
        sender.send_frame(k, base)
    wait_for(lambda: receiver.stats().in_order == 20, "the first 20 frames")
    forged = make_frame(19 + 2**31 - 1, INT64_MAX)
    forged.sent_time_ns = INT64_MAX
    sender.send(wire.encode(forged))
    wait_for(lambda: receiver.stats().malformed == 1, "the forged frame, counted")
    for k in range(20, 60):
        sender.send_frame(k, base)
    wait_for(lambda: receiver.stats().in_order == 60, "the real frames after it")
    stats = receiver.stats()
    assert stats.too_old == 0 and stats.lost == 0 and stats.restarts == 0
    assert receiver.newest_of(0).sequence == 59
    assert receiver.stop_recording().frames == 60


def test_a_forward_jump_of_two_to_the_31_counts_no_two_billion_lost(receiver, sender_to):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    for k in range(10):
        sender.send_frame(k, base)
    sender.send(wire.encode(make_frame(9 + 2**31, base + 10 * FRAME_SPACING_NS)))
    for k in range(10, 20):
        sender.send_frame(k, base)
    wait_for(lambda: receiver.stats().newest_sequence == 19, "the stream after the jump")
    assert receiver.stats().lost <= plausibility.MAX_SEQUENCE_JUMP


# --------------------------------------------------------------------------------------
# The bridge's status datagram


def _status(profile: dict) -> bytes:
    cast = [{"id": 0, "name": "anna", "devices": ["sim"], "profile": profile}]
    return json.dumps({"format": STATUS_FORMAT, "cast": cast}).encode()


@pytest.fixture
def real_profile() -> dict:
    return open_performer("sim://clap?height=1.70").calibration()


def _send_from(host: str, port: int, data: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((host, 0))
        sock.sendto(data, (LOOPBACK, port))


def test_a_status_from_another_host_than_the_stream_s_is_refused(real_profile):
    port = free_udp_port()
    listener = BridgeStatusListener(port, source=LOOPBACK).start()
    giant = {**real_profile, "height": 500.0}
    try:
        _send_from(FORGER, port, _status(giant))
        wait_for(lambda: listener.refused == 1, "the forged status, refused")
        assert listener.latest() is None and listener.cast() == {}
        _send_from(LOOPBACK, port, _status(real_profile))
        wait_for(lambda: listener.latest() is not None, "the bridge's status")
        assert listener.cast()[0]["profile"]["height"] == pytest.approx(1.70)
        _send_from(FORGER, port, _status(giant))
        wait_for(lambda: listener.refused == 2, "the second forged status, refused")
        assert listener.cast()[0]["profile"]["height"] == pytest.approx(1.70)
    finally:
        listener.stop()


def test_the_source_is_the_stream_s_sender_once_frames_arrive(receiver, sender_to, real_profile):
    """The live session's wiring: the listener asks the receiver where frames come from;
    a status that came before any frame is held, then judged."""
    port = free_udp_port()
    listener = BridgeStatusListener(port, source=lambda: receiver.sender).start()
    try:
        _send_from(FORGER, port, _status({**real_profile, "height": 500.0}))
        time.sleep(0.3)
        assert receiver.sender is None and listener.latest() is None  # not judged yet
        sender_to(receiver.port).send_frame(0, time.monotonic_ns())
        wait_for(lambda: receiver.sender == LOOPBACK, "the stream's sender")
        assert listener.latest() is None and listener.refused == 1
        _send_from(LOOPBACK, port, _status(real_profile))
        wait_for(lambda: listener.latest() is not None, "the bridge's status")
        assert listener.cast()[0]["profile"]["height"] == pytest.approx(1.70)
    finally:
        listener.stop()


@pytest.mark.parametrize(
    "change",
    [
        {"height": 500.0},
        {"height": 0.3},
        {"segments": {"thigh": 40.0}},
    ],
)
def test_a_status_profile_outside_the_performer_limits_is_left_out(real_profile, change):
    profile = json.loads(json.dumps(real_profile))
    for key, value in change.items():
        if isinstance(value, dict):
            profile[key].update(value)
        else:
            profile[key] = value
    port = free_udp_port()
    listener = BridgeStatusListener(port, source=LOOPBACK).start()
    try:
        _send_from(LOOPBACK, port, _status(profile))
        wait_for(lambda: listener.latest() is not None, "the status")
        assert listener.cast()[0]["profile"] is None
        assert listener.implausible_profiles() == 1
    finally:
        listener.stop()
    assert cast_of(json.loads(_status(real_profile)))[0]["profile"] == real_profile


def test_a_flood_of_ever_new_performer_ids_holds_at_most_max_performers_rings(receiver, sender_to):
    """255 performer ids, ten frames each: rings for the first 16 only (memory bounded by
    16 x ring_capacity frames), the rest refused, counted and said once."""
    from lucy_live.addon.live.receiver import MAX_PERFORMERS

    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    sequence = 0
    for _round in range(10):
        for performer in range(255):
            frame = make_frame(sequence, base + sequence * 1000)
            frame.performer = performer
            sender.send(wire.encode(frame))
            sequence += 1
        time.sleep(0.01)  # within the receive buffer
    total = 10 * 255
    # Every frame is numbered in order, so each one counts in ``received`` (a refused one
    # too, and in ``malformed``: both under one hold of the receiver's lock); waiting on
    # the sum of the two passed one datagram early on a loaded machine (2389 malformed).
    stats = wait_for(lambda: (s := receiver.stats()).received >= total and s, "all")
    assert set(receiver.performers()) == set(range(MAX_PERFORMERS))
    assert stats.malformed == 10 * (255 - MAX_PERFORMERS)
    assert f"more than {MAX_PERFORMERS} performers" in stats.last_error


def _studio_frame(k: int, base: int, studio_offset_ns: int) -> wire.Frame:
    frame = make_frame(k, base + k * FRAME_SPACING_NS)
    frame.studio_time_ns = frame.capture_time_ns + studio_offset_ns
    return frame


def test_one_datagram_with_a_far_off_studio_time_is_held_and_a_rejam_is_taken(receiver, sender_to):
    """A plausible sequence and capture time with a studio time a day off (a forgery, or
    one flipped bit in the i64): dropped as a suspect, the studio span untouched, the
    next real frame taken. A studio clock that really moves (re-jammed, two frames agree)
    is followed."""
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    offset = 1_800_000_000 * 10**9  # the studio clock: ns since the epoch, in 2027
    for k in range(20):
        sender.send(wire.encode(_studio_frame(k, base, offset)))
    wait_for(lambda: receiver.stats().in_order == 20, "the first 20 frames")
    span = receiver.studio_span()
    sender.send(wire.encode(_studio_frame(20, base, offset + 86_400 * 10**9)))
    wait_for(lambda: receiver.stats().malformed == 1, "the forged frame, counted")
    assert receiver.studio_span() == span
    for k in range(20, 30):
        sender.send(wire.encode(_studio_frame(k, base, offset)))
    wait_for(lambda: receiver.stats().in_order == 30, "the real frames after it")
    assert receiver.stats().malformed == 1 and receiver.stats().lost == 0
    # A re-jam by two hours: the first frame is held, the second confirms it.
    rejam = offset + 7_200 * 10**9
    for k in range(30, 40):
        sender.send(wire.encode(_studio_frame(k, base, rejam)))
    wait_for(lambda: receiver.stats().in_order == 39, "the re-jammed frames")
    assert receiver.stats().malformed == 2
    assert receiver.newest_of(0).studio_time_ns == base + 39 * FRAME_SPACING_NS + rejam
