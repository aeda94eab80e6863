"""LiveReceiver on real loopback sockets: datagrams sent from the test with a plain
socket (drops, reordering, duplicates, garbage) are counted exactly; stop frees the port;
the ring stays bounded under a flood; recording writes a take the bridge's reader loads."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from lucy_live.addon import take_io
from lucy_live.addon.live import POINT_LOST, POINT_OK, LiveReceiver, LiveReceiverError
from lucy_live.common import take, wire
from lucy_live.common.timecode import Rate, Timecode

from ...wire_v1 import encode_v1
from .helpers import FRAME_SPACING_NS, LOOPBACK, make_frame, wait_for


@pytest.fixture
def receiver():
    live = LiveReceiver(0).start()
    yield live
    live.stop()


def arrived(receiver: LiveReceiver, datagrams: int):
    """Whether the thread has taken in ``datagrams`` datagrams (good and bad)."""

    def check():
        stats = receiver.stats()
        return stats if stats.received + stats.malformed >= datagrams else None

    return check


def test_binds_loopback_and_reports_the_granted_buffer(receiver):
    assert receiver.running and receiver.address == LOOPBACK and receiver.port > 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receiver.requested_receive_buffer)
        granted = probe.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    assert receiver.receive_buffer_bytes == granted > 0
    assert receiver.stats().receive_buffer_bytes == granted


def test_drops_reordering_duplicates_and_garbage_are_counted_exactly(receiver, sender_to):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    good = list(range(0, 200))
    dropped = {17, 18, 19, 50, 120, 121, 199 - 1}
    order = [k for k in good if k not in dropped]
    # Reorder: 60 sent after 64, 100 after 105 (both late, both fill their own gap).
    order.remove(60)
    order.insert(order.index(64) + 1, 60)
    order.remove(100)
    order.insert(order.index(105) + 1, 100)
    duplicates = [5, 64, 60, 150, 150]  # each sent again right after its first copy
    garbage = [
        b"",
        b"LUCY",
        b"not a frame at all",
        bytes(2000),  # too long for v1
        wire.encode(make_frame(300, base))[:-1],  # cut short
        b"X" + wire.encode(make_frame(301, base))[1:],  # bad magic
        bytearray(wire.encode(make_frame(302, base))),  # CRC broken below
    ]
    garbage[-1][40] ^= 0xFF
    sent = 0
    for k in order:
        sender.send_frame(k, base)
        sent += 1
        for _ in range(duplicates.count(k)):
            sender.send_frame(k, base)
            sent += 1
        if k == 30:
            for junk in garbage:
                sender.send(bytes(junk))
                sent += 1
    stats = wait_for(arrived(receiver, sent), f"{sent} datagrams")
    assert stats.malformed == len(garbage)
    assert stats.received == len(order) + len(duplicates)
    assert stats.late == 2
    assert stats.repeated == len(duplicates)
    assert stats.in_order == len(order) - 2
    assert stats.too_old == 0 and stats.restarts == 0
    assert stats.lost == len(dropped)
    assert stats.newest_sequence == 199
    # The last-second counts slide: at the newest frame's arrival it is counted; two
    # seconds later nothing is, and the totals stay.
    newest_arrival_ns = stats.time_ns - round(stats.newest_age_s * 1e9)
    at_newest = receiver.stats(now_ns=newest_arrival_ns)
    assert at_newest.in_order_last_s >= 1 and at_newest.received_last_s >= 1
    quiet = receiver.stats(now_ns=stats.time_ns + 2_000_000_000)
    assert quiet.received_last_s == quiet.malformed_last_s == quiet.lost_last_s == 0
    assert quiet.frames_per_s == 0.0 and quiet.received == stats.received
    assert stats.internal_errors == 0 and stats.last_error == ""


def test_a_restarted_bridge_is_a_new_stream(receiver, sender_to):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    for k in range(50):
        sender.send_frame(k, base)
    wait_for(arrived(receiver, 50), "the first stream")
    later = base + 60 * FRAME_SPACING_NS
    for k in range(20):
        sender.send_frame(k, later)
    stats = wait_for(arrived(receiver, 70), "the second stream")
    assert stats.restarts == 1 and stats.in_order == 70
    assert stats.late == stats.repeated == stats.lost == 0
    assert stats.newest_sequence == 19
    sample = receiver.sample_at(later + 5 * FRAME_SPACING_NS)
    assert sample.before_sequence == 5 and not sample.clamped  # the new stream's frame 5


def test_a_bridge_on_a_rebooted_pc_is_a_new_stream_after_one_dropped_frame(receiver, sender_to):
    """Its clock started again near 0: numbers and times behind the old stream's."""
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    for k in range(50):
        sender.send_frame(k, base)
    wait_for(arrived(receiver, 50), "the first stream")
    rebooted = base - 3_600 * 10**9  # an hour earlier
    for k in range(20):
        sender.send_frame(k, rebooted)
    stats = wait_for(arrived(receiver, 70), "the rebooted bridge's stream")
    assert (stats.restarts, stats.malformed, stats.repeated) == (1, 1, 0)  # frame 0 dropped
    assert stats.newest_sequence == 19 and stats.in_order == 69
    sample = receiver.sample_at(rebooted + 5 * FRAME_SPACING_NS)
    assert sample.before_sequence == 5 and not sample.clamped  # the new stream's frame 5


def test_stop_joins_closes_and_frees_the_port_for_a_new_receiver():
    first = LiveReceiver(0).start()
    port = first.port
    with pytest.raises(LiveReceiverError, match=str(port)):
        LiveReceiver(port).start()  # a unicast port is exclusive
    first.stop()
    assert not first.running
    # The thread is joined (the port it served is in its name); the port is free again.
    assert f"lucy-live-receiver-{port}" not in [t.name for t in threading.enumerate()]
    first.stop()  # idempotent
    with LiveReceiver(port) as second:
        assert second.port == port and second.running
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            sender.sendto(wire.encode(make_frame(0, time.monotonic_ns())), (LOOPBACK, port))
        wait_for(arrived(second, 1), "a frame on the rebound port")
    assert not second.running
    with pytest.raises(LiveReceiverError, match="already started"):
        second.start()


def test_stop_before_start_and_threads_left_behind():
    before = {t.ident for t in threading.enumerate()}
    LiveReceiver(0).stop()
    live = LiveReceiver(0).start()
    live.stop()
    left = [t for t in threading.enumerate() if t.ident not in before]
    assert left == []


def test_the_ring_stays_bounded_under_a_flood(sender_to):
    with LiveReceiver(0, ring_capacity=64) as receiver:
        sender = sender_to(receiver.port)
        base = time.monotonic_ns()
        # 1 us apart: the whole flood is within the 2 s horizon, so the capacity binds.
        datagrams = [wire.encode(make_frame(k, base + k * 1_000)) for k in range(20_000)]
        for datagram in datagrams:
            sender.send(datagram)
        # The kernel may drop some of a flood; the last frame is resent until it lands.
        wait_for(
            lambda: sender.send(datagrams[-1]) or receiver.stats().newest_sequence == 19_999,
            "the flood's last frame",
        )
        stats = receiver.stats()
        assert stats.ring_frames == 64
        assert stats.in_order + stats.late + stats.lost == 20_000  # every number accounted for
    with LiveReceiver(0, ring_capacity=100_000, horizon_s=0.5) as receiver:
        sender = sender_to(receiver.port)
        for k in range(2_000):
            sender.send_frame(k, base, x=float(k))  # 10 ms apart: the horizon binds
        wait_for(
            lambda: sender.send_frame(1_999, base) and receiver.stats().newest_sequence == 1_999,
            "the last frame",
        )
        stats = receiver.stats()
        assert stats.ring_frames <= 51 and stats.ring_span_s <= 0.5


def test_health_goes_stale_then_lost_and_per_point_status_follows_the_wire(sender_to):
    with LiveReceiver(0, stale_after_s=0.25, lost_after_s=1.0) as receiver:
        sender = sender_to(receiver.port)
        base = time.monotonic_ns()
        frame = make_frame(0, base)
        frame.status[1] = wire.STATUS_STALE
        frame.status[2] = wire.STATUS_LOST
        frame.status[3] = wire.STATUS_ABSENT  # never carried
        frame.status[4] = wire.STATUS_WARNING
        frame.camera = None
        sender.send(wire.encode(frame))
        stats = wait_for(arrived(receiver, 1), "the frame")
        arrival_ns = stats.time_ns - int(stats.newest_age_s * 1e9)
        now = receiver.stats(now_ns=arrival_ns + 100_000_000)
        assert now.point_status == ("ok", "stale", "lost", "lost", "ok", "ok", "ok")
        assert now.strain_status == POINT_OK and now.camera_status == POINT_LOST
        later = receiver.stats(now_ns=arrival_ns + 500_000_000)
        assert later.point_status[0] == "stale" and later.strain_status == "stale"
        gone = receiver.stats(now_ns=arrival_ns + 1_500_000_000)
        assert set(gone.point_status) == {POINT_LOST}
        assert gone.point_ok_age_s[0] == pytest.approx(1.5) and gone.point_ok_age_s[3] is None


def test_sample_now_uses_separate_delays_for_body_camera_and_lens(receiver, sender_to):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns() - 2_000_000_000  # frames captured over the last 2 s
    for k in range(100):
        sender.send_frame(k, base, x=float(k))
    wait_for(arrived(receiver, 100), "100 frames")
    now = base + 95 * FRAME_SPACING_NS
    sample = receiver.sample_now(0.100, 0.200, 0.305, now_ns=now)
    assert sample.capture_time_ns == base + 85 * FRAME_SPACING_NS
    assert sample.positions[0, 0] == pytest.approx(85.0)
    camera = sample.camera
    assert camera.pan == pytest.approx(75.0) and camera.pose_time_ns == now - 200_000_000
    assert camera.lens_time_ns == now - 305_000_000
    assert not sample.clamped
    assert receiver.capture_time_for(0.5, now_ns=now) == now - 500_000_000
    future = receiver.sample_now(0.0, now_ns=base + 500 * FRAME_SPACING_NS)
    assert future.clamped and future.before_sequence == 99  # held, not extrapolated


def test_follow_clock_maps_now_onto_the_capture_clock(sender_to):
    with LiveReceiver(0, clock="follow") as receiver:
        sender = sender_to(receiver.port)
        ahead = time.monotonic_ns() + 3_600 * 1_000_000_000  # a capture clock an hour ahead
        for k in range(10):
            sender.send_frame(k, ahead)
        wait_for(arrived(receiver, 10), "10 frames")
        target = receiver.capture_time_for(0.0)
        # "Now" lands just after the newest capture time (the fastest frame's path), not an
        # hour away from it as the same-machine mapping would put it.
        behind_newest_ns = target - (ahead + 9 * FRAME_SPACING_NS)
        assert 0 <= behind_newest_ns < 60 * 1_000_000_000
        assert receiver.sample_now(0.05).before_sequence >= 4


def test_note_applied_is_counted(receiver):
    for _ in range(7):
        receiver.note_applied()
    receiver.note_applied(3)
    stats = receiver.stats()
    assert stats.applied == 10 and stats.applied_per_s == 10.0


def test_recording_writes_a_take_the_bridge_reader_loads(receiver, sender_to, tmp_path):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    sender.send_frame(0, base)  # before recording: not in the take
    wait_for(arrived(receiver, 1), "the first frame")
    path = receiver.start_recording(tmp_path / "live.take", header={"lens": {"x": 1}})
    with pytest.raises(LiveReceiverError, match="already recording"):
        receiver.start_recording(tmp_path / "other.take")
    sent = {}
    for k in [1, 2, 4, 3, 3, 5]:  # 3 late, then repeated: recorded once
        sent.setdefault(k, sender.send_frame(k, base, x=float(k)))
    sender.send(b"garbage")
    wait_for(arrived(receiver, 8), "8 datagrams")
    assert receiver.stats().recorded_frames == 5
    summary = receiver.stop_recording()
    assert summary.path == path and summary.frames == 5 and summary.errors == 0
    assert receiver.stop_recording() is None
    loaded = take.load(path)
    assert [f.sequence for f in loaded.frames] == [1, 2, 4, 3, 5]  # arrival order
    assert loaded.datagrams == [sent[k] for k in [1, 2, 4, 3, 5]]
    assert loaded.header["format"] == take.HEADER_FORMAT
    assert loaded.header["wire_version"] == wire.VERSION and loaded.header["lens"] == {"x": 1}
    assert loaded.report.truncated_bytes == loaded.report.corrupt_records == 0
    arrays = take_io.load_take(path)
    np.testing.assert_allclose(arrays.positions[:, 0, 0], [1, 2, 3, 4, 5])  # capture order
    with pytest.raises(take.TakeError, match="already exists"):
        receiver.start_recording(path)  # a take is never overwritten
    assert not receiver.recording


def test_settings_that_cannot_work_are_refused_before_anything_binds():
    with pytest.raises(ValueError, match="not a multicast address"):
        LiveReceiver(0, multicast_group=LOOPBACK)
    with pytest.raises(ValueError, match="clock"):
        LiveReceiver(0, clock="wall")


def test_sequence_numbers_wrapping_at_two_to_the_32_interpolate_across_the_wrap(
    receiver, sender_to
):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    start = (1 << 32) - 3
    for k in (0, 1, 2, 4, 3, 5):  # 0xFFFFFFFD .. 0xFFFFFFFF, 0x1, late 0x0, 0x2
        frame = make_frame((start + k) % (1 << 32), base + k * FRAME_SPACING_NS, x=float(k))
        sender.send(wire.encode(frame))
    stats = wait_for(arrived(receiver, 6), "6 frames")
    assert (stats.in_order, stats.late, stats.lost, stats.restarts) == (5, 1, 0, 0)
    sample = receiver.sample_at(base + 2 * FRAME_SPACING_NS + FRAME_SPACING_NS // 2)
    assert (sample.before_sequence, sample.after_sequence) == ((1 << 32) - 1, 0)
    assert sample.positions[0, 0] == pytest.approx(2.5)


def test_v2_fields_reach_the_newest_frame_and_the_sample_and_v1_frames_still_count(
    receiver, sender_to
):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns() - 1_000_000_000
    for k in range(10):  # an old bridge's v1 frames, then a v2 bridge's
        frame = make_frame(k, base + k * FRAME_SPACING_NS, x=float(k))
        if k >= 5:
            frame.studio_time_ns = 1_798_000_000_000_000_000 + k * FRAME_SPACING_NS
            frame.timecode = Timecode(90_000 + k, Rate.FPS_50)
            frame.performer = 7
            sender.send(wire.encode(frame))
        else:
            sender.send(encode_v1(frame))
    stats = wait_for(arrived(receiver, 10), "10 frames")
    assert stats.received == 10 and stats.malformed == 0 and stats.lost == 0
    newest = receiver.newest()
    assert newest.performer == 7 and newest.timecode == Timecode(90_009, Rate.FPS_50)
    # Each performer has its own ring: performer 7's frames are found under its id.
    sample = receiver.sample_at(base + 7 * FRAME_SPACING_NS + FRAME_SPACING_NS // 4, performer=7)
    assert sample.studio_time_ns == 1_798_000_000_000_000_000 + 7 * FRAME_SPACING_NS + (
        FRAME_SPACING_NS // 4
    )
    assert sample.timecode == Timecode(90_007, Rate.FPS_50) and sample.performer == 7
    old = receiver.sample_at(base + 2 * FRAME_SPACING_NS)
    assert (old.studio_time_ns, old.timecode, old.performer) == (None, None, 0)
    assert old.positions[0, 0] == pytest.approx(2.0)


STUDIO_EPOCH_NS = 1_798_000_000_000_000_000  # an instant in 2026, ns since the Unix epoch


def test_two_performers_interleaved_on_one_stream_each_have_their_own_frames(receiver, sender_to):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns() - 1_000_000_000
    for k in range(8):  # as a bridge of two performers sends: one frame each per cycle
        for performer in (0, 1):
            frame = make_frame(
                2 * k + performer, base + k * FRAME_SPACING_NS, x=k + 10.0 * performer
            )
            frame.performer = performer
            frame.studio_time_ns = STUDIO_EPOCH_NS + k * FRAME_SPACING_NS
            sender.send(wire.encode(frame))
    stats = wait_for(arrived(receiver, 16), "16 frames")
    assert (stats.in_order, stats.lost, stats.repeated) == (16, 0, 0)
    assert stats.performer_frames == ((0, 8), (1, 8))
    assert receiver.performers() == {0: 8, 1: 8}
    middle = base + 3 * FRAME_SPACING_NS + FRAME_SPACING_NS // 2
    first, second = receiver.sample_at(middle), receiver.sample_at(middle, performer=1)
    assert first.positions[0, 0] == pytest.approx(3.5)  # never a blend of the two performers
    assert second.positions[0, 0] == pytest.approx(13.5)
    assert (first.performer, second.performer) == (0, 1)
    assert receiver.sample_at(middle, performer=5) is None  # an id nobody sent
    # Every frame of one performer after a capture time, oldest first, for a consumer
    # that must see each frame once however seldom it asks (the calibration wizard).
    after = receiver.frames_of_after(1, base + 4 * FRAME_SPACING_NS)
    assert [f.sequence for f in after] == [11, 13, 15]
    assert [f.sequence for f in receiver.frames_of_after(0, None)] == list(range(0, 16, 2))
    assert receiver.frames_of_after(0, base + 7 * FRAME_SPACING_NS) == []
    assert receiver.frames_of_after(5, None) == []


def test_a_sample_found_by_studio_time_needs_no_shared_monotonic_clock(receiver, sender_to):
    """The bridge's monotonic clock has an origin unrelated to this machine's (here: a
    day off): frames are found by their studio time alone, and the capture time of the
    sample is interpolated from the frames' own capture times."""
    sender = sender_to(receiver.port)
    foreign_base = 86_400 * 10**9 * 3  # another machine's monotonic clock
    for k in range(6):
        frame = make_frame(k, foreign_base + k * FRAME_SPACING_NS, x=float(k))
        frame.studio_time_ns = STUDIO_EPOCH_NS + k * FRAME_SPACING_NS
        sender.send(wire.encode(frame))
    wait_for(arrived(receiver, 6), "6 frames")
    asked = STUDIO_EPOCH_NS + 2 * FRAME_SPACING_NS + FRAME_SPACING_NS // 4
    sample = receiver.sample_at_studio(asked)
    assert not sample.clamped and sample.positions[0, 0] == pytest.approx(2.25)
    assert sample.studio_time_ns == asked
    assert sample.capture_time_ns == foreign_base + 2 * FRAME_SPACING_NS + FRAME_SPACING_NS // 4
    camera = receiver.camera_at_studio(asked)
    assert camera is not None and camera.pose_time_ns == sample.capture_time_ns
    assert receiver.sample_at_studio(STUDIO_EPOCH_NS - 1).clamped  # before the first frame
    # The sender's studio clock is years behind this machine's: the offset says so.
    offset_ms = receiver.stats().studio_clock_offset_ms
    assert offset_ms == pytest.approx((time.time_ns() - STUDIO_EPOCH_NS) / 1e6, rel=1e-3)


def test_v1_frames_have_no_studio_time_to_find(receiver, sender_to):
    sender = sender_to(receiver.port)
    base = time.monotonic_ns()
    for k in range(3):
        sender.send(encode_v1(make_frame(k, base + k * FRAME_SPACING_NS)))
    stats = wait_for(arrived(receiver, 3), "3 frames")
    assert receiver.sample_at_studio(time.time_ns()) is None
    assert stats.studio_clock_offset_ms is None
