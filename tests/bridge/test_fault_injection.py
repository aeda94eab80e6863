"""Fault injection: every device's emulator through noise, drops, truncation and bit flips,
and hostile datagrams at every receiver. Whatever comes out must be physically plausible
and finite, every damaged record counted, and every buffer bounded. Fixed seeds: a
failure replays exactly.

The emulators' records are fed to the parsers directly (the bytes a pty would carry), so
that thousands of records cost milliseconds; the transports have their own tests.
"""

from __future__ import annotations

import math
import socket
import struct
import time
import zlib

import numpy as np
import pytest

from lucy_live.bridge import registry
from lucy_live.bridge.assemble import Assembler
from lucy_live.bridge.devices import adc, fastrak, flock, freed, glove5dt, liberty, osc, vmc
from lucy_live.bridge.emulators.faults import Faults
from lucy_live.bridge.emulators.serial_devices import (
    AdcEmulator,
    FastrakEmulator,
    FlockEmulator,
    FreedSerialEmulator,
    Glove5dtEmulator,
    LibertyEmulator,
)
from lucy_live.bridge.emulators.udp_devices import VmcUdpEmulator
from lucy_live.bridge.motion import open_motion
from lucy_live.bridge.samples import CameraRecord, StrainRecord, TrackerRecord
from lucy_live.common import wire
from lucy_live.common.body import POINT_COUNT

MOTION = "sim://calisthenics?height=1.8&seed=5&speed=max"
CAMERA = "sim://camera?seed=4&speed=max"
CYCLES = 400

FAULTS = {
    "noise": dict(noise=0.01),
    "drop": dict(drop=0.01),
    "truncate": dict(truncate=0.1),
    "flip": dict(flip=0.01),
    "all": dict(noise=0.005, drop=0.005, truncate=0.05, flip=0.005),
}


def _fastrak(binary: bool):
    items = (2, 11, 1) if binary else (2, 4, 1)
    lists = {s: fastrak.OutputList(items) for s in (1, 2, 3, 4)}
    emulator = FastrakEmulator(None, open_motion(MOTION), [0, 1, 2, 3])
    emulator.power_on()
    emulator.on_host_bytes(b"".join(fastrak.init_commands(lists, binary=binary, units="in")))
    return emulator, lambda: fastrak.FastrakParser(lists, binary=binary), fastrak.LIMITS


def _liberty():
    emulator = LibertyEmulator(None, open_motion(MOTION), list(range(POINT_COUNT)))
    emulator.power_on()
    emulator.on_host_bytes(b"".join(liberty.init_commands()))
    stations = range(1, POINT_COUNT + 1)
    return emulator, lambda: liberty.LibertyParser(stations=stations), liberty.LIMITS


def _flock():
    mode = flock.DATA_MODES["position_quaternion"]
    emulator = FlockEmulator(None, open_motion(MOTION), list(range(POINT_COUNT)))
    emulator.power_on()
    emulator.on_host_bytes(
        b"".join(data for data, _ in flock.init_sequence(POINT_COUNT, mode, scale_in=72))
    )
    birds = {a: mode for a in range(1, POINT_COUNT + 1)}
    return emulator, lambda: flock.FlockParser(birds, scale_in=72), flock.LIMITS


def _glove():
    emulator = Glove5dtEmulator(None, open_motion(MOTION), [4], hand="hand.R")
    return emulator, glove5dt.Glove5dtParser, None


def _adc():
    emulator = AdcEmulator(None, open_motion(MOTION), [])
    emulator.power_on()
    return emulator, lambda: adc.AdcParser(9), None


def _freed():
    emulator = FreedSerialEmulator(None, open_motion(CAMERA), [])
    return emulator, freed.FreedParser, None


DEVICES = {
    "fastrak-binary": lambda: _fastrak(True),
    "fastrak-ascii": lambda: _fastrak(False),
    "liberty": _liberty,
    "flock": _flock,
    "glove5dt": _glove,
    "adc": _adc,
    "freed": _freed,
}


def _feed(make_parser, stream: bytes, seed: int):
    """Feed ``stream`` in reads of random sizes, as a serial port delivers it."""
    parser = make_parser()
    rng = np.random.default_rng(seed)
    out, start = [], 0
    while start < len(stream):
        size = int(rng.integers(1, 200))
        out.extend(parser.feed(stream[start : start + size]))
        start += size
    return parser, out


def _stream(emulator, faults: Faults) -> tuple[bytes, list[bytes]]:
    cycles = [emulator.cycle(k) for k in range(CYCLES)]
    return b"".join(faults.apply(c) for c in cycles), cycles


def _assert_plausible(record, limits) -> None:
    if isinstance(record, TrackerRecord):
        assert record.position is not None and record.orientation is not None
        assert all(math.isfinite(v) for v in (*record.position, *record.orientation)), record
        assert math.hypot(*record.position) <= limits.max_range_m, record
        assert math.isclose(sum(q * q for q in record.orientation), 1.0, abs_tol=1e-6), record
    elif isinstance(record, StrainRecord):
        assert all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in record.values), record
    else:
        assert isinstance(record, CameraRecord)
        values = (record.pan, record.tilt, record.roll, *record.position)
        assert all(math.isfinite(v) for v in values), record
        assert abs(record.tilt) <= 90.0 and math.hypot(*record.position) <= 100.0, record


def _key(record):
    if isinstance(record, TrackerRecord):
        return record.station
    return record.camera_id if isinstance(record, CameraRecord) else 0


def _values(record) -> np.ndarray:
    if isinstance(record, TrackerRecord):
        return np.array(record.position)
    if isinstance(record, StrainRecord):
        return np.array(record.values)
    return np.array([*record.position, record.pan / 360, record.tilt / 360, record.roll / 360])


@pytest.mark.parametrize("device", list(DEVICES))
def test_a_clean_stream_loses_nothing_to_the_plausibility_checks(device):
    # The limits must never refuse a real performance: every record of a clean stream of
    # the fastest simulated motion comes out, with nothing counted.
    emulator, make_parser, _ = DEVICES[device]()
    stream, cycles = _stream(emulator, Faults())
    parser, out = _feed(make_parser, stream, seed=1)
    expected = sum(len(make_parser().feed(c)) for c in cycles)
    assert expected >= CYCLES
    assert len(out) == expected
    assert (parser.stats.errors, parser.stats.rejected, parser.stats.bytes_skipped) == (0, 0, 0)


@pytest.mark.parametrize("fault", list(FAULTS))
@pytest.mark.parametrize("device", list(DEVICES))
def test_damaged_streams_give_only_plausible_readings_close_to_the_truth(device, fault):
    emulator, make_parser, limits = DEVICES[device]()
    faults = Faults(seed=11, **FAULTS[fault])
    stream, cycles = _stream(emulator, faults)
    parser, out = _feed(make_parser, stream, seed=2)
    truth: dict[object, list[np.ndarray]] = {}
    for cycle in cycles:
        for record in make_parser().feed(cycle):
            truth.setdefault(_key(record), []).append(_values(record))
    sent = sum(len(v) for v in truth.values())
    for record in out:
        _assert_plausible(record, limits)
        # Close to some true reading of the same sensor: within the rate-of-change limit
        # (a flip in a low mantissa bit is undetectable, and harmless).
        nearest = np.min(np.abs(np.array(truth[_key(record)]) - _values(record)).max(axis=1))
        assert nearest <= 0.61, (record, nearest)
    stats = parser.stats
    damaged = sum(faults.injected[k] for k in ("noise", "drop", "truncate", "flip"))
    assert damaged > 0
    # Every damaged record is counted: as a resynchronisation or as a refused reading.
    assert stats.errors + stats.rejected > 0
    assert len(out) <= sent
    if device != "adc":  # fixed-length records: every byte is accounted for
        record_length = len(cycles[0]) // len(make_parser().feed(cycles[0]))
        assert stats.bytes_seen == (
            len(out) * record_length + stats.bytes_skipped + parser.pending_bytes
        )
    # Much of the stream survives (a 47-byte ASCII record meets several faults at once).
    assert len(out) >= sent * 0.3


def test_the_issue_liberty_noise_and_truncation_no_longer_reach_a_sample():
    # The issue's Liberty case: 943 of 2,076 records wrong after noise, up to 8.6e36 m.
    emulator, make_parser, limits = _liberty()
    faults = Faults(noise=0.02, truncate=0.2, seed=3)
    stream, _ = _stream(emulator, faults)
    parser, out = _feed(make_parser, stream, seed=4)
    for record in out:
        _assert_plausible(record, limits)
    assert parser.stats.rejected > 0 and parser.stats.details


@pytest.mark.parametrize("device", list(DEVICES))
def test_garbage_never_grows_a_parser_buffer(device):
    _, make_parser, _ = DEVICES[device]()
    parser = make_parser()
    rng = np.random.default_rng(7)
    for _ in range(64):
        parser.feed(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    assert parser.pending_bytes <= 512
    assert parser.stats.errors > 0


def test_a_one_bit_flip_that_keeps_the_framing_is_refused_by_the_range():
    record = liberty.encode_record(1, position_in=(10.0, 5.0, 2.0))
    parser = liberty.LibertyParser()
    assert len(parser.feed(record)) == 1
    damaged = bytearray(record)
    damaged[8 + 3] ^= 0x20  # x's exponent: 10 in becomes about 1.8e20 in
    assert parser.feed(bytes(damaged)) == []
    assert parser.stats.rejected == 1


def test_a_jump_between_records_is_refused_unless_the_next_record_agrees():
    parser = liberty.LibertyParser()
    near = liberty.encode_record(1, position_in=(10.0, 0.0, 0.0))
    far = liberty.encode_record(1, position_in=(90.0, 0.0, 0.0))  # 2 m away
    assert len(parser.feed(near)) == 1
    assert parser.feed(far) == []  # one damaged-looking record: refused
    assert parser.stats.details["jump between consecutive records"] == 1
    assert len(parser.feed(far)) == 1  # a second one agrees: the sensor really moved
    assert len(parser.feed(near)) == 0  # and back again is once more a jump


def test_a_non_unit_quaternion_is_refused():
    parser = liberty.LibertyParser()
    assert parser.feed(liberty.encode_record(1, quaternion=(2.0, 0.0, 0.0, 0.0))) == []
    assert parser.stats.details == {"orientation not a unit quaternion": 1}


# --- VMC --------------------------------------------------------------------------------


def _tracker(name: str, x: float, quaternion=(0.0, 0.0, 0.0, 1.0)) -> bytes:
    return osc.encode_message("/VMC/Ext/Tra/Pos", name, x, 1.0, 0.0, *quaternion)


def test_vmc_absurd_poses_and_blend_values_are_refused_and_counted():
    parser = vmc.VmcParser()
    nan, inf = float("nan"), float("inf")
    datagram = osc.encode_bundle(
        [
            _tracker("waist", 1e30),
            _tracker("head", nan),
            _tracker("hand.L", 0.5, (0.0, 0.0, 0.0, 3.0)),
            _tracker("hand.R", 0.5),
            *[
                osc.encode_message("/VMC/Ext/Blend/Val", f"s{i}", v)
                for i, v in enumerate((nan, inf, -inf, 1e30, -0.5, 0.25))
            ],
            osc.encode_message("/VMC/Ext/Blend/Apply"),
        ]
    )
    (packet,) = parser.feed_datagram(datagram)
    assert list(packet.trackers) == ["hand.R"]
    assert packet.blend == {"s5": 0.25}
    assert parser.stats.rejected == 3 + 5
    assert parser.stats.details["blend value outside 0..1"] == 5


def test_junk_vmc_datagrams_make_no_frames():
    parser = vmc.VmcParser()
    rng = np.random.default_rng(5)
    frames = 0
    for i in range(1000):
        junk = rng.integers(0, 256, int(rng.integers(1, 200)), dtype=np.uint8).tobytes()
        if i % 2:
            junk = osc.encode_message("/VMC/Ext/OK", 1) if i % 4 == 1 else b"#bundle\0" + junk
        frames += len(parser.feed_datagram(junk))
    assert frames == 0
    assert parser.stats.errors > 0


def test_blend_values_without_apply_stay_bounded():
    parser = vmc.VmcParser()
    for i in range(5 * vmc.MAX_NAMES):
        parser.feed_datagram(osc.encode_message("/VMC/Ext/Blend/Val", f"shape{i}", 0.5))
    assert parser.blend_names_waiting == vmc.MAX_NAMES
    assert parser.stats.errors == 4 * vmc.MAX_NAMES


def test_one_message_per_datagram_assembles_whole_frames_at_ok_or_t():
    emulator = VmcUdpEmulator(("127.0.0.1", 9), open_motion(MOTION))
    bundled, unbundled = vmc.VmcParser(), vmc.VmcParser()
    whole, pieces = [], []
    for k in range(20):
        datagram = emulator.datagram(k)
        whole.extend(bundled.feed_datagram(datagram))
        for message in osc.parse_packet(datagram):
            single = osc.encode_message(message.address, *message.args)
            pieces.extend(unbundled.feed_datagram(single))
    # The last frame completes when the next one starts.
    assert len(pieces) == len(whole) - 1 == 19
    for a, b in zip(whole, pieces, strict=False):
        assert a.trackers.keys() == b.trackers.keys()
        for name in a.trackers:
            assert a.trackers[name].position == b.trackers[name].position
        assert a.blend == b.blend
    assert unbundled.stats.errors == unbundled.stats.rejected == 0


def test_one_message_per_datagram_without_ok_or_t_completes_when_a_tracker_repeats():
    parser = vmc.VmcParser()
    out = []
    for k in range(3):
        for name in ("waist", "head"):
            out.extend(parser.feed_datagram(_tracker(name, 0.1 * k)))
    assert [sorted(p.trackers) for p in out] == [["head", "waist"]] * 2


# Per-byte rates for datagrams of about a kilobyte (0.01 would break nearly every one).
DATAGRAM_FAULTS = {
    "noise": dict(noise=0.0005),
    "drop": dict(drop=0.0005),
    "truncate": dict(truncate=0.2),
    "flip": dict(flip=0.001),
    "all": dict(noise=0.0002, drop=0.0002, truncate=0.1, flip=0.0005),
}


@pytest.mark.parametrize("fault", list(DATAGRAM_FAULTS))
def test_vmc_emulator_through_faults_gives_only_plausible_frames(fault):
    emulator = VmcUdpEmulator(("127.0.0.1", 9), open_motion(MOTION))
    faults = Faults(seed=13, **DATAGRAM_FAULTS[fault])
    parser = vmc.VmcParser()
    packets = []
    for k in range(CYCLES):
        packets.extend(parser.feed_datagram(faults.apply(emulator.datagram(k))))
    assert packets
    for packet in packets:
        for record in packet.trackers.values():
            _assert_plausible(record, vmc.LIMITS)
        assert all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in packet.blend.values())
    assert parser.stats.errors + parser.stats.rejected > 0


# --- FreeD over UDP ---------------------------------------------------------------------


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_a_freed_datagram_stuffed_with_messages_is_one_reading():
    # The issue: 2,068 valid D1 messages in one datagram became 2,068 frames.
    reader = registry.make_reader(f"freed+udp://127.0.0.1:{_free_udp_port()}")
    reader.connect()
    try:
        camera = open_motion(CAMERA)
        messages = [
            freed.encode_d1(camera.sample([k / 50]).record(0, camera.camera_id))
            for k in range(2068)
        ]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            sender.sendto(b"".join(messages[:40]), ("127.0.0.1", reader.port_number))
        records = []
        while not records:
            records = reader.read()
        assert len(records) == 1
        assert reader.stats.details["extra messages in one datagram"] == 1
    finally:
        reader.close()


# --- the last lines before the wire -----------------------------------------------------


def test_the_assembler_refuses_non_finite_values_and_counts_them():
    assembler = Assembler()
    assembler.expect_points(range(POINT_COUNT))
    assembler.update_point(0, (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0), wire.STATUS_OK, 1)
    assembler.update_point(0, (float("nan"), 0.0, 0.0), None, wire.STATUS_OK, 2)
    assembler.update_point(1, None, (float("inf"), 0.0, 0.0, 0.0), wire.STATUS_OK, 2)
    positions = np.full((POINT_COUNT, 3), np.nan)
    valid = np.zeros(POINT_COUNT, bool)
    valid[2] = True
    assembler.update_points(positions, np.full((POINT_COUNT, 4), np.nan), valid, 3)
    assembler.update_strain(range(9), [float("nan")] * 9, 3)
    assembler.update_camera(wire.CameraState(pan=float("inf")), 3)
    assert assembler.refused == {
        "non-finite position": 1,
        "non-finite orientation": 1,
        "non-finite point": 1,
        "non-finite strain": 1,
        "non-finite camera value": 1,
    }
    frame = assembler.frame(4)
    assert np.isfinite(frame.positions).all() and np.isfinite(frame.orientations).all()
    assert frame.positions[0] == pytest.approx((0.1, 0.2, 0.3))
    wire.decode(wire.encode(frame))


def test_the_wire_encoder_refuses_non_finite_values():
    frame = wire.Frame(status=np.zeros(POINT_COUNT, np.uint8))
    frame.positions[3, 1] = np.nan
    with pytest.raises(wire.WireError, match=r"point 3 \(hand.L\) has a non-finite value"):
        wire.encode(frame)
    frame.positions[3, 1] = 0.0
    frame.strain_status, frame.strain = wire.STATUS_OK, np.array([np.inf], np.float32)
    with pytest.raises(wire.WireError, match="strain"):
        wire.encode(frame)


def _with_value(datagram: bytes, offset: int, value: float) -> bytes:
    data = bytearray(datagram)
    struct.pack_into("<f", data, offset, value)
    body = bytes(data[:-4])
    return body + struct.pack("<I", zlib.crc32(body))


def test_the_wire_decoder_refuses_a_datagram_carrying_non_finite_values():
    frame = wire.Frame(status=np.zeros(POINT_COUNT, np.uint8))
    good = wire.encode(frame)
    bad = _with_value(good, wire.HEADER.size + wire.POINT.size + 8, float("nan"))
    with pytest.raises(wire.WireError, match="non-finite"):
        wire.decode(bad)
    batch = wire.decode_batch([good, bad, good])
    assert batch.rejected == [1] and len(batch) == 2


# --- hostile UDP at every receiver ------------------------------------------------------


def test_hostile_datagrams_at_a_running_bridge_never_reach_a_frame(tmp_path):
    from lucy_live.bridge import config
    from lucy_live.bridge.runtime import Bridge

    vmc_port, freed_port, out_port = _free_udp_port(), _free_udp_port(), _free_udp_port()
    studio = config.loads(
        f"""
[output]
port = {out_port}
rate_hz = 50
clock = "vmc"
[[device]]
name = "vmc"
url = "vmc+udp://127.0.0.1:{vmc_port}"
[[device]]
name = "camera"
url = "freed+udp://127.0.0.1:{freed_port}"
"""
    )
    bridge = Bridge(studio, status_port=0, publish_live=False)
    frames: list[wire.Frame] = []
    bridge.on_frame.append(frames.append)
    rng = np.random.default_rng(17)
    camera = open_motion(CAMERA)
    d1 = freed.encode_d1(camera.sample([0.0]).record(0, camera.camera_id))
    nan = float("nan")
    hostile = [
        *(
            rng.integers(0, 256, int(rng.integers(1, 1500)), dtype=np.uint8).tobytes()
            for _ in range(300)
        ),
        *(osc.encode_message("/VMC/Ext/Blend/Val", f"s{i}", 0.5) for i in range(600)),
        _tracker("waist", 1e30),
        _tracker("head", nan),
        osc.encode_bundle([_tracker("hand.L", nan), osc.encode_message("/VMC/Ext/OK", 1)]),
    ]
    bridge.start()
    try:
        vmc_runner, camera_runner = bridge.runners
        deadline = time.monotonic() + 20
        # Each runner binds its port on its own thread: a datagram sent before is lost.
        while not (vmc_runner.state.connected and camera_runner.state.connected):
            assert time.monotonic() < deadline, "the device ports were never bound"
            bridge.wait(0.01)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            for datagram in hostile:
                sender.sendto(datagram, ("127.0.0.1", vmc_port))
                sender.sendto(datagram, ("127.0.0.1", freed_port))
            sender.sendto(d1 * 50, ("127.0.0.1", freed_port))
        while vmc_runner.reader.stats.bytes_seen < sum(len(d) for d in hostile):
            assert time.monotonic() < deadline, "datagrams did not arrive"
            bridge.wait(0.05)
        while camera_runner.state.records == 0:
            assert time.monotonic() < deadline, "the FreeD datagram did not arrive"
            bridge.wait(0.05)
    finally:
        bridge.stop()
    vmc_stats = vmc_runner.reader.stats
    assert vmc_runner.state.records == 0  # nothing the VMC port got became a sample
    assert vmc_runner.reader.parser.blend_names_waiting <= vmc.MAX_NAMES
    assert vmc_stats.errors >= 300 and vmc_stats.rejected >= 2
    assert camera_runner.state.records == 1  # 50 messages in one datagram: one reading
    for frame in frames:  # the fallback clock's frames: finite, VMC points never ok
        assert np.isfinite(frame.positions).all() and np.isfinite(frame.orientations).all()
        assert (frame.status[frame.status != wire.STATUS_ABSENT] == wire.STATUS_LOST).all()


def test_hostile_datagrams_at_the_monitor_are_counted_not_fatal():
    from lucy_live.bridge.monitor import Monitor

    port = _free_udp_port()
    while True:  # the monitor needs port and port + 1
        try:
            monitor = Monitor("127.0.0.1", port)
            break
        except OSError:
            port = _free_udp_port()
    rng = np.random.default_rng(23)
    status = '{"format": "lucy-live.bridge-status", "devices": %s}'
    datagrams = [
        (port, rng.integers(0, 256, 200, dtype=np.uint8).tobytes()),
        (port + 1, rng.integers(0, 256, 200, dtype=np.uint8).tobytes()),
        (port + 1, (status % "[1]").encode()),
        (port + 1, (status % '{"a": 1}').encode()),
        (port + 1, (status % '[{"name": "x", "records": "many"}]').encode()),
        (port + 1, (status % '[{"name": "\\u001b[2J\\u001b]0;owned\\u0007"}]').encode()),
    ]
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            for target, data in datagrams:
                sender.sendto(data, ("127.0.0.1", target))
        deadline = time.monotonic() + 20
        while monitor.bad < 5 or monitor.status is None:
            assert time.monotonic() < deadline, monitor.bad
            monitor.poll(0.05)
        line = monitor.report_line()
    finally:
        monitor.close()
    assert monitor.bad == 5
    assert "\x1b" not in line and "\x07" not in line and "\\x1b[2J" in line


@pytest.mark.parametrize("fault", list(FAULTS))
def test_freed_datagrams_through_faults_give_only_plausible_readings(fault):
    from lucy_live.bridge.emulators.udp_devices import FreedUdpEmulator

    emulator = FreedUdpEmulator(("127.0.0.1", 9), open_motion(CAMERA))
    emulator.socket.close()
    faults = Faults(seed=19, **FAULTS[fault])
    parser = freed.FreedParser()
    out = []
    for k in range(CYCLES):
        out.extend(parser.feed_datagram(faults.apply(emulator.datagram(k))))
    assert out and len(out) <= CYCLES
    for record in out:
        _assert_plausible(record, None)
    assert parser.stats.errors + parser.stats.rejected > 0


@pytest.mark.parametrize("device", ["fastrak-binary", "liberty", "flock", "glove5dt", "freed"])
def test_an_unplug_mid_record_and_a_reconnect_elsewhere_resume_cleanly(device):
    # Unplugged in the middle of a record; plugged back in 2 s of motion later, so every
    # sensor is somewhere else. Readers that set a unit up again hand their stats to a
    # fresh parser (FASTRAK, Flock); the others keep theirs, torn record and all: either
    # way the new positions are followed (a jump is confirmed by the next record).
    emulator, make_parser, limits = DEVICES[device]()
    rng = np.random.default_rng(29)
    before = b"".join(emulator.cycle(k) for k in range(100))
    cut = int(rng.integers(len(before) // 2, len(before)))
    after = b"".join(emulator.cycle(k) for k in range(300, 400))
    first = make_parser()
    out = first.feed(before[:cut])
    second = make_parser()
    second.stats = first.stats
    resumed = second.feed(after)
    expected = len(make_parser().feed(after))
    assert len(resumed) == expected  # nothing lost after the reconnect
    kept = first.feed(after)  # the same parser, its torn record still buffered
    sensors = len(make_parser().feed(emulator.cycle(0)))
    # At most the record joined to the torn one, and each sensor's first (a jump), lost.
    assert len(kept) >= expected - 1 - sensors
    assert first.stats.errors + first.stats.rejected > 0
    for record in out + resumed + kept:
        _assert_plausible(record, limits)
