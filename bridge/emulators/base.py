"""The loop every emulator shares: answer the host, stream at the device's rate, misbehave
on request. Subclasses only know their protocol (see :mod:`.serial_devices`)."""

from __future__ import annotations

import math
import select
import threading
import time

import numpy as np

from ..placement import Placement
from .faults import Faults
from .pty_link import PtyLink

BLOCK = 64  # performer samples computed per numpy call (sampling one at a time is slow)
MAX_RATE_HZ = 10_000.0  # records (or cycles, or datagrams) per second an emulator sends
RATE_FORM = f"records per second, a finite number > 0 and at most {MAX_RATE_HZ:g}"


def emulator_rate(rate_hz, default_hz: float) -> float:
    """``rate_hz`` (records per second; None: ``default_hz``) checked: a rate of 0, below
    0, not finite or over :data:`MAX_RATE_HZ` is a ValueError naming it, never a default
    taken silently or a flood."""
    if rate_hz is None:
        return default_hz
    number = isinstance(rate_hz, int | float) and not isinstance(rate_hz, bool)
    if not number or not math.isfinite(rate_hz) or not 0 < rate_hz <= MAX_RATE_HZ:
        raise ValueError(f"rate {rate_hz!r}: expected {RATE_FORM}")
    return float(rate_hz)


class PoseSource:
    """The performer's sensors at device sample times, in studio frame (cached in blocks).

    A performer with a finite ``duration_s`` loops, so an emulator can run for as long as
    asked. ``points`` are indices into the performer's BODY_POINTS.
    """

    def __init__(self, motion, rate_hz: float) -> None:
        self.motion = motion
        self.rate_hz = rate_hz
        self._block_start = -1
        self._block = None

    def time_of(self, k: int) -> float:
        t = k / self.rate_hz
        duration = getattr(self.motion, "duration_s", None)
        if duration:
            t %= duration
        return t

    def at(self, k: int):
        """(positions (7, 3), orientations (7, 4), valid (7,), strain (9,)) of sample k."""
        start = k - k % BLOCK
        if start != self._block_start:
            times = np.array([self.time_of(i) for i in range(start, start + BLOCK)])
            self._block = self.motion.sample(times)
            self._block_start = start
        i = k - start
        s = self._block
        return s.positions[i], s.orientations[i], s.valid[i], s.strain[i]


class SerialEmulator:
    """A device on a pty. Subclasses implement :meth:`on_host_bytes`, :meth:`cycle`
    (the bytes of one output cycle at sample index k) and :attr:`streaming`.

    The device's time runs from power-on (the start of :meth:`run`), streaming or not:
    sample k is the pose ``k / cycle_rate_hz()`` seconds after power-on, a poll answers
    the sample of the moment (:meth:`poll_index`), a stream started late starts at the
    moment, and ``duration_s`` ends the run that long after power-on even if no host ever
    starts the stream. A ``speed=max`` performer has no wall clock to follow: its time is
    the samples sent or polled (each poll is the next sample) plus the time spent idle."""

    device = "device"
    default_rate_hz = 100.0
    camera = False  # True: driven by the camera operator (sim://camera), not a performer

    def __init__(
        self,
        link: PtyLink,
        motion,
        points: list[int],
        *,
        faults: Faults | None = None,
        placement: Placement | None = None,
        rate_hz: float | None = None,
    ) -> None:
        self.link = link
        self.motion = motion
        self.points = points
        self.faults = faults or Faults()
        self.placement = placement or Placement()
        self.rate_hz = emulator_rate(rate_hz, self.default_rate_hz)
        self.realtime = bool(getattr(motion, "realtime", True))
        self.streaming = False
        self.sample_index = 0
        self._powered_at = time.monotonic()  # s, monotonic: the device's time zero
        self._idle_s = 0.0  # speed=max: seconds spent not streaming (device time too)
        self.cycles_sent = 0
        self.bytes_sent = 0
        self.bytes_lost = 0  # did not fit the line (the host was not reading)
        self._out = bytearray()

    @classmethod
    def cli_options(cls, points: list[int], bones: bool) -> dict:
        """Keyword arguments of this emulator that ``lucy-bridge emulate`` derives from
        its ``--points`` (body point indices) and ``--bones`` (none by default)."""
        return {}

    # --- protocol hooks -------------------------------------------------------------
    def power_on(self) -> None:
        """Reset to the power-up state (also after :meth:`PtyLink.vanish`)."""
        self.streaming = False

    def on_host_bytes(self, data: bytes) -> None:
        raise NotImplementedError

    def cycle(self, k: int) -> bytes:
        raise NotImplementedError

    def cycle_rate_hz(self) -> float:
        return self.rate_hz

    def take_output(self) -> bytes:
        """The bytes queued for the host and not yet written to the line (replies and
        records), taken from the queue: what the host reads next, without a line."""
        data = bytes(self._out)
        self._out.clear()
        return data

    # --- helpers for subclasses ----------------------------------------------------
    def reply(self, data: bytes) -> None:
        """Answer a command (replies are not subject to injected faults)."""
        self._out += data

    def poll_index(self, now: float | None = None) -> int:
        """The sample a poll (a single-record command) answers: the moment ``now``
        (monotonic seconds; None: now), counted from power-on at :meth:`cycle_rate_hz`
        (speed=max: the next sample, whatever ``now``)."""
        if self.realtime:
            now = time.monotonic() if now is None else now
            return int((now - self._powered_at) * self.cycle_rate_hz())
        k = self.sample_index
        self.sample_index += 1
        return k

    def device_time_s(self, now: float) -> float:
        """Seconds of device time since power-on at monotonic ``now`` (speed=max: the
        samples sent or polled, at the cycle rate, plus the time spent idle)."""
        if self.realtime:
            return now - self._powered_at
        return self.sample_index / self.cycle_rate_hz() + self._idle_s

    def pose_source(self) -> PoseSource:
        if getattr(self, "_poses", None) is None or self._poses.rate_hz != self.cycle_rate_hz():
            self._poses = PoseSource(self.motion, self.cycle_rate_hz())
        return self._poses

    # --- the loop ------------------------------------------------------------------
    def _flush(self, deadline: float) -> None:
        while self._out:
            written = self.link.write(bytes(self._out))
            del self._out[:written]
            self.bytes_sent += written
            if not self._out:
                return
            if not self.realtime and time.monotonic() < deadline:
                # As fast as possible means as fast as the host reads: wait for room.
                select.select([], [self.link.master], [], 0.01)
                continue
            # In real time a device's UART does not wait for a slow host.
            self.bytes_lost += len(self._out)
            self._out.clear()

    def run(self, stop: threading.Event, duration_s: float | None = None) -> None:
        """Emulate until ``stop`` is set (or ``duration_s`` of device time has passed since
        power-on, whether or not a host started the stream)."""
        self.power_on()
        self._powered_at = start = last = time.monotonic()
        self._idle_s = 0.0
        paced_rate = None  # the cycle rate the stream is paced at; None: not streaming
        while not stop.is_set():
            now = time.monotonic()
            if not (self.streaming and self.link.present):
                self._idle_s += now - last
            last = now
            if duration_s is not None and self.device_time_s(now) > duration_s:
                break
            if self.faults.vanished(now - start):
                if self.link.present:
                    self.link.vanish()
                    self.faults.injected["vanish"] += 1
                    self._out.clear()
                paced_rate = None
                time.sleep(0.01)
                continue
            if not self.link.present:
                self.link.appear()
                self.power_on()
            data = self.link.read()
            if data:
                self.on_host_bytes(data)
            if self._out:
                self._flush(now + 1.0)
            if not self.streaming:
                paced_rate = None
                select.select([self.link.master], [], [], 0.005)
                continue
            rate = self.cycle_rate_hz()
            if self.realtime:
                if rate != paced_rate:
                    # The stream (re)starts, or its rate changed: at the moment, on the
                    # grid of the rate it now runs at.
                    self.sample_index = int((now - self._powered_at) * rate)
                    paced_rate = rate
                due = self._powered_at + self.sample_index / rate
                if due > now:
                    select.select([self.link.master], [], [], min(due - now, 0.005))
                    continue
            payload = self.cycle(self.sample_index)
            self.sample_index += 1
            self.cycles_sent += 1
            self._out += self.faults.apply(payload)
            self._flush(time.monotonic() + 1.0)
