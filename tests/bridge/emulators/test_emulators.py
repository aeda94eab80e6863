"""Emulators answer the devices' real commands (byte level), and a pty link unplugs and
plugs back in the way a USB adapter does."""

from __future__ import annotations

import os
import threading
import time

import numpy as np
import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.devices import fastrak, flock, freed, glove5dt, liberty
from lucy_live.bridge.emulators.faults import Faults
from lucy_live.bridge.emulators.pty_link import PtyLink
from lucy_live.bridge.emulators.serial_devices import (
    AdcEmulator,
    FastrakEmulator,
    FlockEmulator,
    FreedSerialEmulator,
    Glove5dtEmulator,
    LibertyEmulator,
)
from lucy_live.bridge.motion import open_motion
from lucy_live.common.body import SensorSamples


class StillPerformer:
    """A hand-written pose: every sensor at a known place, turned a known way."""

    rate_hz = 60.0
    duration_s = None
    realtime = False

    def sample(self, times_s):
        n = len(times_s)
        positions = np.tile(np.arange(21, dtype=float).reshape(7, 3) / 20.0, (n, 1, 1))
        half = np.radians(30.0) / 2
        orientations = np.tile([np.cos(half), 0.0, 0.0, np.sin(half)], (n, 7, 1))
        strain = np.tile(np.linspace(0.1, 0.9, 9), (n, 1))
        return SensorSamples(
            np.asarray(times_s, float), positions, orientations, np.ones((n, 7), bool), strain
        )


@pytest.fixture
def link(tmp_path):
    pty = PtyLink(tmp_path / "device")
    yield pty
    pty.close()


def test_fastrak_powers_up_ascii_inches_default_list_and_obeys_commands(link):
    unit = FastrakEmulator(link, StillPerformer(), [0, 1, 2])
    unit.power_on()
    assert not unit.streaming and not unit.binary and unit.units == "in"
    unit.on_host_bytes(b"P")
    replied = unit.take_output()
    record = replied[:47]
    assert record[:3] == b"01 " and record.endswith(b"\r\n") and len(replied) == 3 * 47
    unit.on_host_bytes(b"fuO1,2,11,0\rl3,0\rC")
    assert unit.binary and unit.units == "cm" and unit.streaming and unit.active == [1, 2]
    cycle = unit.cycle(0)
    parser = fastrak.FastrakParser(
        {1: fastrak.OutputList((2, 11, 0)), 2: fastrak.OutputList()}, binary=True, units="cm"
    )
    records = parser.feed(cycle)
    assert [r.station for r in records] == [1, 2]
    # Half a command waits for the rest; "c" stops streaming.
    unit.on_host_bytes(b"O2,2")
    unit.on_host_bytes(b",1\rc")
    assert unit.output_lists[2].items == (2, 1) and not unit.streaming


def test_flock_needs_auto_configuration_before_group_mode_streams_every_bird(link):
    birds = FlockEmulator(link, StillPerformer(), list(range(7)))
    birds.power_on()
    birds.on_host_bytes(b"P\x23\x01@")  # group mode and stream, but not auto-configured
    assert len(birds.cycle(0)) == 13  # only the master bird (Y record + address)
    birds.on_host_bytes(b"P\x32\x07")
    birds.on_host_bytes(bytes((0xF3,)) + b"]" + bytes((0xF3,)) + b"P\x03\x01\x00")
    cycle = birds.cycle(0)
    assert len(cycle) == 6 * 13 + 15
    modes = {a: flock.DATA_MODES["position_angles"] for a in range(1, 8)}
    modes[3] = flock.DATA_MODES["position_quaternion"]
    records = flock.FlockParser(modes, scale_in=36).feed(cycle)
    assert [r.station for r in records] == list(range(1, 8))
    birds.on_host_bytes(bytes((0xF3,)) + b"O\x03")  # examine bird 3's scaling: 72 inches
    assert birds.take_output() == b"\x01\x00"


def test_glove_answers_init_info_single_and_stream(link):
    glove = Glove5dtEmulator(link, StillPerformer(), [3], hand="hand.L")
    glove.power_on()
    glove.on_host_bytes(b"AG")
    replied = glove.take_output()
    assert replied[0] == glove5dt.INIT_REPLY and replied[1:3] == b"BR"
    assert len(replied) == 33
    glove.on_host_bytes(b"C")
    (record,) = glove5dt.Glove5dtParser().feed(glove.take_output())
    # Left hand: channels 0..3 of the seed's nine, ring+pinky read twice.
    expected = np.round(np.linspace(0.1, 0.9, 9)[[0, 1, 2, 3, 3]] * 255) / 255
    assert record.values == pytest.approx(tuple(expected))
    glove.on_host_bytes(b"D")
    assert glove.streaming


def test_liberty_and_freed_and_adc_cycles(link):
    unit = LibertyEmulator(link, StillPerformer(), [0, 1])
    unit.power_on()
    assert unit.cycle(0) == b""  # ASCII output is not emulated
    unit.on_host_bytes(b"F1\rO*,2,7,8\rC\r")
    records = liberty.LibertyParser((2, 7, 8)).feed(unit.cycle(0))
    assert [r.station for r in records] == [1, 2]
    camera = FreedSerialEmulator(link, open_motion("sim://camera?speed=max"), [])
    camera.power_on()
    camera.on_host_bytes(freed.encode_d0(1))
    assert freed.decode_d1(camera.take_output()).camera_id == 1
    board = AdcEmulator(link, StillPerformer(), [], channels=9)
    assert board.cycle(0).count(b",") == 8


def test_streaming_through_the_pty_reaches_a_pyserial_port(link):
    unit = FastrakEmulator(link, StillPerformer(), [0])
    stop = threading.Event()
    thread = threading.Thread(target=unit.run, args=(stop,), kwargs={"duration_s": 1.0})
    thread.start()
    try:
        port = serial.Serial(str(link.path), 115200, timeout=0.5)
        port.write(b"C")
        data = port.read(47 * 3)
        port.close()
    finally:
        stop.set()
        thread.join()
    records = fastrak.FastrakParser({1: fastrak.OutputList()}, binary=False).feed(data)
    assert len(records) >= 2
    assert records[0].position == pytest.approx(
        unit.placement.to_device((0.0, 0.05, 0.1), (1, 0, 0, 0))[0], abs=0.0001
    )


def test_vanish_unplugs_the_link_and_appear_plugs_a_new_one(tmp_path):
    pty = PtyLink(tmp_path / "dev")
    first = os.readlink(pty.path)
    port = serial.Serial(str(pty.path), 115200, timeout=0.2)
    pty.vanish()
    assert not pty.path.exists()
    with pytest.raises(serial.SerialException):
        port.read(1)
    port.close()
    pty.appear()
    assert pty.path.exists() and pty.present
    assert first.startswith("/dev/") and os.readlink(pty.path).startswith("/dev/")
    port = serial.Serial(str(pty.path), 115200, timeout=0.2)
    pty.write(b"back")
    assert port.read(4) == b"back"
    port.close()
    pty.close()


def test_fault_rates_are_honoured_and_reproducible():
    record = bytes(range(200)) * 5
    faults = Faults(noise=0.01, drop=0.01, truncate=0.0, seed=3)
    damaged = [faults.apply(record) for _ in range(50)]
    total = 50 * len(record)
    assert 0.005 * total < faults.injected["noise"] < 0.02 * total
    assert 0.005 * total < faults.injected["drop"] < 0.02 * total
    again = Faults(noise=0.01, drop=0.01, seed=3)
    assert [again.apply(record) for _ in range(50)] == damaged
    cutter = Faults(truncate=1.0, seed=1)
    assert all(len(cutter.apply(record)) < len(record) for _ in range(20))
    with pytest.raises(ValueError, match="--noise 2 is not a rate"):
        Faults(noise=2)


def test_vanish_schedule():
    once = Faults(vanish_s=1.0, vanish_at_s=2.0)
    assert [once.vanished(t) for t in (1.9, 2.0, 2.9, 3.1, 10.0)] == [
        False,
        True,
        True,
        False,
        False,
    ]
    repeating = Faults(vanish_s=1.0, vanish_at_s=2.0, vanish_every_s=5.0)
    assert [repeating.vanished(t) for t in (2.5, 3.5, 7.5, 8.5)] == [True, False, True, False]


def test_realtime_emulator_keeps_its_rate(link):
    performer = StillPerformer()
    performer.realtime = True
    board = AdcEmulator(link, performer, [], rate_hz=200.0)
    stop = threading.Event()
    thread = threading.Thread(target=board.run, args=(stop,), kwargs={"duration_s": 0.5})
    port = serial.Serial(str(link.path), 115200, timeout=0.1)
    start = time.monotonic()
    thread.start()
    thread.join(5)
    elapsed = time.monotonic() - start
    port.close()
    # 0.5 s of device time at 200 lines/s: about 100 lines, paced, not as fast as possible.
    assert 95 <= board.cycles_sent <= 102
    assert elapsed >= 0.45


@settings(max_examples=100, deadline=None)
@given(
    st.binary(max_size=400),
    st.sampled_from(
        [FastrakEmulator, FlockEmulator, Glove5dtEmulator, LibertyEmulator, FreedSerialEmulator]
    ),
)
def test_garbage_from_the_host_never_breaks_an_emulator(tmp_path_factory, data, cls):
    link = PtyLink(tmp_path_factory.mktemp("fuzz") / "device")
    try:
        motion = (
            open_motion("sim://camera?speed=max")
            if cls is FreedSerialEmulator
            else StillPerformer()
        )
        unit = cls(link, motion, [0, 1])
        unit.power_on()
        for start in range(0, len(data), 7):
            unit.on_host_bytes(data[start : start + 7])
        assert len(getattr(unit, "_pending", b"")) <= 256
        unit.cycle(0)
    finally:
        link.close()


def test_fastrak_answers_lf_terminated_commands_and_errors_as_the_unit_does(link):
    # The PyPI driver fastrakserialdriver ends parameter commands with LF.
    unit = FastrakEmulator(link, StillPerformer(), [0, 1])
    unit.power_on()
    unit.on_host_bytes(b"fO1,2,11,1\nO2,2,11,1\nC")
    assert unit.streaming and unit.binary
    assert unit.output_lists[1].items == (2, 11, 1) and unit.take_output() == b""
    unit.on_host_bytes(b"O1,2,99\rO7,2\rl1,5\rZ")
    assert unit.take_output() == fastrak.ERROR_RECORD * 4
    assert unit.output_lists[1].items == (2, 11, 1)
