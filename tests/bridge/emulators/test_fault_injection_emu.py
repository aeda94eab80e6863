"""The emulators behave as the devices do over time: a poll answers the pose of the moment,
the device's time runs from power-on whether or not a host ever starts the stream, a rate
is records per second (finite, > 0) or refused, and every injected fault is counted where
the user reads it.

Real pseudo-terminals with pyserial on the host end, real UDP sockets; a realtime
performer (``sim://clap``, speed 1) so that "the moment" moves."""

from __future__ import annotations

import math
import socket
import threading
import time

import pytest
import serial

from lucy_live.bridge.devices import fastrak, flock, glove5dt, liberty
from lucy_live.bridge.emulators.base import MAX_RATE_HZ
from lucy_live.bridge.emulators.faults import Faults
from lucy_live.bridge.emulators.pty_link import PtyLink
from lucy_live.bridge.emulators.serial_devices import (
    FastrakEmulator,
    FlockEmulator,
    FreedSerialEmulator,
    Glove5dtEmulator,
    LibertyEmulator,
)
from lucy_live.bridge.emulators.udp_devices import FreedUdpEmulator, VmcUdpEmulator
from lucy_live.bridge.motion import open_motion
from lucy_live.common.body import BODY_POINTS

HAND = BODY_POINTS.index("hand.R")
POLLS = 6
POLL_GAP_S = 0.15


@pytest.fixture
def link(tmp_path):
    pty = PtyLink(tmp_path / "device")
    yield pty
    pty.close()


def _running(emulator, duration_s=None):
    stop = threading.Event()
    thread = threading.Thread(
        target=emulator.run, args=(stop,), kwargs={"duration_s": duration_s}, daemon=True
    )
    thread.start()
    return stop, thread


def _fastrak_poll(port):
    port.write(b"P")
    return fastrak.FastrakParser({1: fastrak.OutputList()}, binary=False).feed(port.read(47))


def _flock_poll(port):
    port.write(flock.CMD_POINT)
    modes = {1: flock.DATA_MODES["position_angles"]}
    return flock.FlockParser(modes, scale_in=36, group=False).feed(port.read(12))


def _glove_poll(port):
    port.write(b"C")
    return glove5dt.Glove5dtParser().feed(port.read(9))


def _liberty_poll(port):
    port.write(b"P\r")
    return liberty.LibertyParser(liberty.DEFAULT_ITEMS).feed(port.read(8 + 12 + 16))


POLLED = {
    "fastrak P": (lambda link, m: FastrakEmulator(link, m, [HAND]), b"", _fastrak_poll),
    "flock B": (lambda link, m: FlockEmulator(link, m, [HAND]), b"", _flock_poll),
    "glove5dt C": (lambda link, m: Glove5dtEmulator(link, m, [HAND]), b"", _glove_poll),
    "liberty P": (lambda link, m: LibertyEmulator(link, m, [HAND]), b"F1\r", _liberty_poll),
}


def _value(record):
    return record.values if hasattr(record, "values") else record.position + record.orientation


@pytest.mark.parametrize("case", list(POLLED))
def test_a_poll_answers_the_pose_of_the_moment(case, link):
    make, setup, poll = POLLED[case]
    emulator = make(link, open_motion("sim://clap?seed=3"))
    stop, thread = _running(emulator)
    try:
        port = serial.Serial(str(link.path), 115200, timeout=2)
        port.write(setup)
        time.sleep(0.05)
        values = []
        for _ in range(POLLS):
            (record,) = poll(port)
            values.append(_value(record))
            time.sleep(POLL_GAP_S)
        port.close()
    finally:
        stop.set()
        thread.join(5)
    # The performer claps: over ~0.9 s of polls the hand (and its fingers) move, so a
    # frozen sample (time advancing only while streaming) repeats one value six times.
    assert len(set(values)) >= POLLS - 1, values
    assert not emulator.streaming and emulator.cycles_sent == 0


def test_a_polled_freed_camera_answers_its_moment_not_its_power_on():
    camera = FreedSerialEmulator(None, open_motion("sim://camera?seed=2"), [])
    camera.power_on()
    # Polled five seconds after power-on, never streamed.
    five_seconds_on = time.monotonic() + 5.0
    assert camera.poll_index(five_seconds_on) == pytest.approx(5.0 * camera.cycle_rate_hz(), abs=2)


@pytest.mark.parametrize(
    "make",
    [
        lambda link: FastrakEmulator(link, open_motion("sim://clap"), [HAND]),
        lambda link: LibertyEmulator(link, open_motion("sim://clap"), [HAND]),
        lambda link: FlockEmulator(link, open_motion("sim://clap?speed=max"), [HAND]),
    ],
    ids=["fastrak realtime", "liberty realtime", "flock speed=max"],
)
def test_seconds_run_from_power_on_when_no_host_starts_the_stream(make, link):
    emulator = make(link)
    start = time.monotonic()
    stop, thread = _running(emulator, duration_s=0.5)
    thread.join(10)
    stopped_after = time.monotonic() - start
    alive = thread.is_alive()
    stop.set()
    thread.join(5)
    assert not alive, "the emulator never ended: its time ran only while streaming"
    assert 0.45 <= stopped_after < 3.0
    assert emulator.cycles_sent == 0


def test_a_stream_started_late_carries_the_moment_and_ends_on_time(link):
    unit = FastrakEmulator(link, open_motion("sim://clap"), [HAND])
    start = time.monotonic()
    stop, thread = _running(unit, duration_s=1.0)
    try:
        time.sleep(0.6)
        port = serial.Serial(str(link.path), 115200, timeout=0.2)
        port.write(b"C")
        thread.join(5)
        port.close()
    finally:
        stop.set()
        thread.join(5)
    elapsed = time.monotonic() - start
    assert elapsed < 2.0
    # Streaming began 0.6 s after power-on: its first record is sample ~72 of 120/s, and
    # only the last ~0.4 s of the device's second is streamed (~48 records).
    assert 30 <= unit.cycles_sent <= 60, unit.cycles_sent
    assert unit.sample_index >= 0.9 * unit.cycle_rate_hz()


@pytest.mark.parametrize("rate", [0, -5, math.nan, math.inf, MAX_RATE_HZ * 2, "60"])
@pytest.mark.parametrize(
    "make",
    [
        lambda rate: FastrakEmulator(None, open_motion("sim://clap"), [HAND], rate_hz=rate),
        lambda rate: FreedUdpEmulator(("127.0.0.1", 9), open_motion("sim://camera"), rate_hz=rate),
    ],
    ids=["serial", "udp"],
)
def test_a_rate_that_is_not_records_per_second_is_refused(make, rate):
    with pytest.raises(ValueError, match=r"rate .*: expected records per second, a finite"):
        make(rate)


def test_the_udp_emulator_counts_every_fault_it_injects():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.settimeout(0.5)
        received = []

        def receive():
            try:
                while True:
                    received.append(receiver.recv(65536))
            except TimeoutError:
                pass

        reading = threading.Thread(target=receive, daemon=True)
        reading.start()
        faults = Faults(flip=0.02, noise=0.01, truncate=0.2, drop=0.1, seed=7)
        sender = VmcUdpEmulator(
            receiver.getsockname(), open_motion("sim://clap"), faults=faults, rate_hz=400.0
        )
        sender.run(threading.Event(), duration_s=0.5)
        reading.join(5)
    # What `lucy-bridge emulate` prints at the end ("faults injected {...}") is this dict:
    # flips, noise and cuts made in each datagram's own damage are counted here too.
    assert all(faults.injected[name] > 0 for name in ("flip", "noise", "truncate", "drop"))
    assert faults.injected["drop"] + sender.sent == sender.sample_index
    assert len(received) == sender.sent
