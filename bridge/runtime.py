"""The running bridge: one thread per device (open, set up, read, reconnect with backoff),
an assembler per performer, the publisher, an optional take, and a status datagram for
``monitor``.

Each performer of the studio (``StudioConfig.performers``) has its own :class:`Assembler`,
fed by that performer's devices. The clock device (one for the whole studio) ends a cycle;
each cycle makes one frame per performer, in id order: the same capture time, studio time
and timecode, the performer's id, consecutive sequence numbers, and the studio camera
(a camera device belongs to no performer: it feeds the first assembler, and the cycle's
other frames carry a copy of that frame's camera).

Threads, not one select loop, because a device's set-up blocks (the Flock's reset takes
3 s, auto-configuration 0.3 s) and an unplugged device must not stall the others.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import threading
import time
from dataclasses import dataclass, field

import serial

from ..common import urls, wire
from ..common.body import BODY_POINTS
from ..common.take import TakeError, TakeWriter, new_take_path
from . import readers
from .assemble import Assembler
from .config import DeviceConfig, StudioConfig
from .publish import Publisher
from .studio_clock import StudioClock
from .transports import TransportError, udp
from .updates import (
    BodyUpdate,
    CameraUpdate,
    CycleEnd,
    PerformanceTime,
    PointUpdate,
    StrainUpdate,
)

BACKOFF_START_S = 0.1
BACKOFF_MAX_S = 2.0
STATUS_INTERVAL_S = 0.5
STATUS_MAGIC = "lucy-live.bridge-status"
BURST_WINDOW_NS = 1_000_000  # clock frames stamped alike within this are one read's cycles
OVER_RATE_FACTOR = 1.5
"""A device sending more than this many times its ``nominal_cycle_hz`` over a second is
over its rate: warned of once (until it is back under), its excess cycles counted in the
status's ``over_rate``."""
RATE_WINDOW_NS = 1_000_000_000


@dataclass
class DeviceState:
    name: str
    url: str
    connected: bool = False
    connects: int = 0
    failures: int = 0
    last_error: str = ""
    records: int = 0
    finished: bool = False
    merged: int = 0  # network clock readings too close to the previous frame to make one
    over_rate: int = 0  # cycles beyond OVER_RATE_FACTOR x the device's nominal rate
    arrival_times: list[int] = field(default_factory=list)


class DeviceRunner(threading.Thread):
    def __init__(self, device: DeviceConfig, bridge: Bridge) -> None:
        super().__init__(name=f"lucy-{device.name}", daemon=True)
        self.device = device
        self.reader = device.reader
        self.bridge = bridge
        self.state = DeviceState(device.name, device.url)
        self.is_clock = False
        # Whose frames this device's updates go into: its performer's (a camera, which is
        # the studio's, goes into the first; Bridge.emit copies it into the others).
        self.assembler: Assembler = bridge.assemblers[device.performer or 0]
        self._points_by_key = dict(device.points)
        # A device fed by datagrams clocks at most twice the frame rate: whoever can send
        # to its port must not be able to make frames by sending faster.
        network = isinstance(self.reader, readers.UdpReader)
        self._min_clock_gap_ns = int(0.5e9 / bridge.studio.rate_hz) if network else 0
        self._last_clock_ns: int | None = None
        self._rate_window: list[int] = []  # [start ns, cycles] of the current second
        self._over_rate_warned = False

    def _count_cycles(self, cycles: int, arrival_ns: int) -> None:
        """Count this read's cycles against the device's nominal rate: over
        ``OVER_RATE_FACTOR`` times it for a second is warned of (once, until it is back
        under) and the excess counted in ``state.over_rate``."""
        nominal = self.reader.nominal_cycle_hz
        if not nominal or not cycles:
            return
        window = self._rate_window
        if not window:
            window[:] = [arrival_ns, 0]
        window[1] += cycles
        elapsed_ns = arrival_ns - window[0]
        if elapsed_ns < RATE_WINDOW_NS:
            return
        allowed = nominal * OVER_RATE_FACTOR * elapsed_ns / 1e9
        excess = int(window[1] - allowed)
        if excess > 0:
            self.state.over_rate += excess
            if not self._over_rate_warned:
                rate = window[1] * 1e9 / elapsed_ns
                self.bridge.event(
                    {
                        "event": "warning",
                        "device": self.device.name,
                        "error": f"{rate:.0f} cycles a second, over {OVER_RATE_FACTOR:g} x "
                        f"the {nominal:g} it sends a second as set up (set faster? another "
                        "unit?); it costs the bridge a core, and the excess is counted in "
                        "over_rate",
                    }
                )
        self._over_rate_warned = excess > 0
        window.clear()

    def _clock(
        self, capture_ns: int, last_byte_ns: int | None, performance_s: float | None
    ) -> None:
        """A cycle of the clock device ended: make a frame, unless a network device
        clocks faster than it may (see ``_min_clock_gap_ns``). ``performance_s``: the
        performance time (s) of a ``speed=max`` performer's cycle, else None."""
        last = self._last_clock_ns
        if (
            self._min_clock_gap_ns
            and last is not None
            and capture_ns - last < self._min_clock_gap_ns
        ):
            self.state.merged += 1
            return
        self._last_clock_ns = capture_ns
        self.bridge.emit(capture_ns, last_byte_ns=last_byte_ns, performance_s=performance_s)

    def run(self) -> None:
        bridge = self.bridge
        backoff = BACKOFF_START_S
        while not bridge.stopping.is_set():
            try:
                self.reader.connect()
            except (
                TransportError,
                readers.DeviceError,
                OSError,
                serial.SerialException,
                urls.UrlError,
            ) as error:
                self._failed(str(error))
                bridge.stopping.wait(backoff)
                backoff = min(backoff * 2.0, BACKOFF_MAX_S)
                continue
            backoff = BACKOFF_START_S
            self._rate_window.clear()  # a set-up's pause is no cycle
            self.state.connected = True
            self.state.connects += 1
            bridge.event({"event": "connected", "device": self.device.name})
            try:
                while not bridge.stopping.is_set():
                    records = self.reader.read()
                    if records:
                        self.deliver(records, time.monotonic_ns())
                    while self.reader.warnings:
                        warning = self.reader.warnings.pop(0)
                        bridge.event(
                            {"event": "warning", "device": self.device.name, "error": warning}
                        )
            except EOFError:
                self.state.finished = True
                bridge.event({"event": "finished", "device": self.device.name})
                if self.is_clock:
                    bridge.stopping.set()
                return
            except (TransportError, OSError, serial.SerialException) as error:
                self._failed(str(error))
                self.mark_lost()
            except Exception as error:
                # A bug must not silently end a device's thread: report it, back off and
                # reconnect, and the other devices stream on regardless.
                self._failed(f"internal error: {type(error).__name__}: {error}")
                self.mark_lost()
                bridge.stopping.wait(backoff)
                backoff = min(backoff * 2.0, BACKOFF_MAX_S)
            finally:
                self.reader.close()
                self.state.connected = False

    def _failed(self, message: str) -> None:
        self.state.failures += 1
        if message != self.state.last_error:
            self.bridge.event({"event": "error", "device": self.device.name, "error": message})
        self.state.last_error = message

    def mark_lost(self) -> None:
        """The device went away: its points (and strain or camera, if it gives them) are
        marked lost in the frames from now on, and a ``lost`` event goes out."""
        reader = self.reader
        self.assembler.device_lost(
            reader.carried_points(self._points_by_key.values()),
            strain=bool(self.device.strain),
            camera=CameraUpdate in reader.yields,
        )
        self.bridge.event({"event": "lost", "device": self.device.name})

    def deliver(self, records: list, arrival_ns: int) -> None:
        """Apply the updates of ``records`` to the assembler, making a frame at each cycle
        end when this device is the clock. ``arrival_ns``: when the read returned."""
        assembler = self.assembler
        points = self._points_by_key
        placement = self.device.placement
        self.state.records += len(records)
        capture_ns = last_byte_ns = arrival_ns
        performance_s = None
        cycles = 0
        for update in self.reader.updates(records, points):
            match update:
                case PointUpdate(key, position, orientation, status, in_transmitter_frame):
                    point = points.get(key)
                    if point is None:
                        continue  # a sensor the studio does not map to a body point
                    if in_transmitter_frame:
                        position, orientation = placement.to_studio(position, orientation)
                    assembler.update_point(point, position, orientation, status, arrival_ns)
                case BodyUpdate(positions, orientations, valid):
                    assembler.update_points(positions, orientations, valid, arrival_ns)
                case StrainUpdate(values):
                    assembler.update_strain(self.device.strain, values, arrival_ns)
                case CameraUpdate(state):
                    assembler.update_camera(state, arrival_ns)
                case PerformanceTime(time_s):
                    # Faster than real time: stamped with the performance's own clock, and
                    # no last byte whose delay would mean something.
                    capture_ns = arrival_ns = self.bridge.virtual_epoch_ns + int(time_s * 1e9)
                    last_byte_ns = None
                    performance_s = time_s
                case CycleEnd():
                    cycles += 1
                    if self.is_clock:
                        self._clock(capture_ns, last_byte_ns, performance_s)
        self._count_cycles(cycles, arrival_ns)


class Bridge:
    """Everything ``lucy-bridge run`` does. ``start()``, then ``wait()`` or ``stop()``.

    A take goes to ``take_path``, or, with ``take_folder``, to a new file there named by
    ``slate`` and the timecode the take opens at (``common.take.take_file_name``)."""

    def __init__(
        self,
        studio: StudioConfig,
        *,
        take_path=None,
        take_folder=None,
        slate: str = "take",
        seconds: float | None = None,
        publish_live: bool = True,
        status_port: int | None = None,
        emulation: dict | None = None,
    ) -> None:
        self.studio = studio
        self.stopping = threading.Event()
        # One assembler per performer, in id order; the first also holds the studio camera.
        self.assemblers = [Assembler(stale_after_s=studio.stale_after_s) for _ in studio.performers]
        self.assembler = self.assemblers[0]
        self._cast_ids = [performer.id for performer in studio.performers]
        self.sequence = 0  # of the next frame: one count for the stream, every performer's
        self.runners = [DeviceRunner(d, self) for d in studio.devices]
        self._calibrations: tuple[dict, dict] | None = None  # (performers, cameras)
        self.seconds = seconds
        # The performers driving emulated devices: recorded as ground truth under
        # "emulation", never as "performers" (an emulated studio stands for hardware, whose
        # takes know nothing of the performer's skeleton).
        self.emulation = dict(emulation or {})
        self.publish_live = publish_live
        self.virtual_epoch_ns = time.monotonic_ns()
        # Free-run counts from here (again from start()), as a speed=max performance's
        # time does from here.
        self.studio_clock = StudioClock(studio.timecode, origin_ns=self.virtual_epoch_ns)
        self.last_timecode = None  # of the newest frame made
        self._emit_lock = threading.Lock()
        self._first_capture_ns: int | None = None
        self._last_capture_ns: int | None = None
        self.out_of_order = 0  # frames not made: capture time not after the previous one
        self._last_emit_ns = 0
        self._last_clock_ns = 0
        self.frames = 0
        self.latencies_ns: list[int] = []  # last byte of a clock record -> datagram sent
        self.on_frame = []
        self.on_event = []  # callbacks for every event, e.g. to report an error at once
        self.events: list[dict] = []
        self.take: TakeWriter | None = None
        self.take_error: str | None = None  # why the take stopped (a full disk), once
        self._timecode_noted = False  # the take's first frame's timecode is in an event
        self._choose_clock()
        for runner in self.runners:
            reader, device, assembler = runner.reader, runner.device, runner.assembler
            if PointUpdate in reader.yields or BodyUpdate in reader.yields:
                assembler.expect_points(reader.carried_points(device.points.values()))
            if device.strain and StrainUpdate in reader.yields:
                assembler.expect_strain()
            if CameraUpdate in reader.yields:
                assembler.expect_camera()
        if take_folder is not None:  # named by slate and timecode (common/take.py)
            take_path = new_take_path(take_folder, slate, self.opening_timecode())
        self.take_path = take_path
        if take_path is not None:
            self.take = TakeWriter(take_path, self.take_header())
        self.publisher = Publisher(studio.address, studio.port, ttl=studio.ttl, take=self.take)
        self.publisher.on_take_failed = self._take_failed
        self.status_port = studio.port + 1 if status_port is None else status_port
        self._status_socket = udp.open_sender(studio.address, self.status_port, ttl=studio.ttl)
        self._threads: list[threading.Thread] = []

    def _choose_clock(self) -> None:
        names = [r.device.name for r in self.runners]
        clock = self.studio.clock
        if clock is None:  # the first device of the best clock rank (trackers first)
            clock = min(self.runners, key=lambda r: r.reader.clock_rank).device.name
        for runner in self.runners:
            runner.is_clock = runner.device.name == clock
        self.clock_name = clock if clock in names else names[0]

    def performer_calibrations(self) -> dict:
        """The virtual performers' profiles (device name -> profile dict), computed once:
        in the take header and in every status datagram, so that a live session can
        drive a character from a ``sim://`` or ``bvh://`` stream with no file by hand."""
        if self._calibrations is None:
            performers, cameras = {}, {}
            for runner in self.runners:
                reader = runner.reader
                if isinstance(reader, readers.PerformerReader):
                    # Open the motion (cheap) so its calibration is known. Not connect():
                    # the first status datagram comes while the performance streams, and
                    # restarting its clock there replayed the first half second.
                    reader.open()
                    # The camera operator's calibration is no performer's: among the
                    # performers it stopped a bake that took it for the performer's profile.
                    table = performers if BodyUpdate in reader.yields else cameras
                    table[runner.device.name] = reader.calibration()
            self._calibrations = (performers, cameras)
        return self._calibrations[0]

    def camera_calibrations(self) -> dict:
        """The virtual camera operators' calibrations (device name -> dict)."""
        self.performer_calibrations()
        return self._calibrations[1]

    def cast(self) -> list[dict]:
        """The studio's performers in id order (the take header's and the status's
        ``"cast"``): ``{"id", "name", "devices": [device names], "profile"}``, the profile
        that of the performer's virtual performer (``sim://``, ``bvh://``: the dict
        ``performers`` holds for it), or None for a performer on real (or emulated)
        devices."""
        calibrations = self.performer_calibrations()
        cast = []
        for performer in self.studio.performers:
            devices = [d.name for d in self.studio.devices if d.performer == performer.id]
            profile = next((calibrations[d] for d in devices if d in calibrations), None)
            cast.append(
                {"id": performer.id, "name": performer.name, "devices": devices, "profile": profile}
            )
        return cast

    def take_header(self) -> dict:
        calibrations = self.performer_calibrations()
        cameras = self.camera_calibrations()
        return {
            **({"lens": self.studio.lens} if self.studio.lens else {}),
            "studio": self.studio.raw,
            "studio_source": self.studio.source,
            "performers": calibrations,
            "cast": self.cast(),
            **({"cameras": cameras} if cameras else {}),
            "point_names": list(BODY_POINTS),
            "wire_version": wire.VERSION,
            "clock": self.clock_name,
            "rate_hz": self.studio.rate_hz,
            # "start" is the label of the take's first frame, known only when it is made:
            # a "timecode" event carries it, and common/take.load fills it in here.
            "timecode": {**self.studio.timecode.to_json(), "start": None},
            **({"emulation": self.emulation} if self.emulation else {}),
        }

    def event(self, event: dict) -> None:
        event = {"time_ns": time.monotonic_ns(), **event}
        self.events.append(event)
        del self.events[:-200]  # bounded
        if self.take is not None and self.take.failed is None:
            try:
                self.take.append_event(event)
            except TakeError as error:
                self._take_failed(error)
        for callback in self.on_event:
            callback(event)

    def _take_failed(self, error: TakeError) -> None:
        """The take cannot be written (a full disk): said once, in a ``take-failed``
        event, the moment it happens; the frames go on being sent, and what the take
        holds stays readable (``TakeWriter.failed``)."""
        if self.take_error is not None:
            return
        self.take_error = str(error)
        self.publisher.take = None
        self.event({"event": "take-failed", "error": self.take_error})

    def emit(
        self,
        capture_ns: int,
        last_byte_ns: int | None = None,
        *,
        from_clock: bool = True,
        performance_s: float | None = None,
    ) -> None:
        """Assemble, publish (and record) one cycle captured at ``capture_ns`` (monotonic
        ns): a frame per performer, in id order, each with its own sequence number.
        ``last_byte_ns``: when the record that completed it arrived, for the latency
        figures; ``from_clock`` is False for the fallback clock's frames;
        ``performance_s``: a ``speed=max`` performance's own time (s), whose timecode
        counts from the start (``StudioClock.performance``)."""
        with self._emit_lock:
            if self.stopping.is_set():
                return
            # Capture times only go forward. The cycles of one read (a burst after a stall,
            # a speed=max emulator) arrived together: each is a frame, 1 ns apart. Anything
            # else not after the previous frame (a fallback frame stamped just before a
            # clock frame took the lock) is not sent.
            last = self._last_capture_ns
            if last is not None and capture_ns <= last:
                if not from_clock or last - capture_ns >= BURST_WINDOW_NS:
                    self.out_of_order += 1
                    return
                capture_ns = last + 1
            self._last_capture_ns = capture_ns
            if self._first_capture_ns is None:
                self._first_capture_ns = capture_ns
            if performance_s is None:
                studio_ns, timecode = self.studio_clock.stamp(capture_ns)
            else:
                studio_ns = self.studio_clock.studio_ns(capture_ns)
                timecode = self.studio_clock.performance(performance_s)
            self.last_timecode = timecode
            camera = None
            for index, performer in enumerate(self._cast_ids):
                frame = self.assemblers[index].frame(
                    capture_ns,
                    studio_time_ns=studio_ns,
                    timecode=timecode,
                    performer=performer,
                    sequence=self.sequence,
                )
                self.sequence = (self.sequence + 1) & 0xFFFFFFFF
                if index == 0:
                    camera = frame.camera
                elif camera is not None:  # the studio's camera, as the cycle's first frame has it
                    frame.camera = dataclasses.replace(camera)
                self._publish(frame, last_byte_ns)
            now = time.monotonic_ns()
            self._last_emit_ns = now
            if from_clock:
                self._last_clock_ns = now
            # --seconds N: a take covers at least N seconds, so the cycle that reaches N
            # is the last one kept.
            if self.seconds is not None and (
                capture_ns - self._first_capture_ns >= self.seconds * 1e9
            ):
                self.stopping.set()

    def _publish(self, frame, last_byte_ns: int | None) -> None:
        """Send (and record) one performer's frame of a cycle, under the emit lock."""
        datagram = self.publisher.publish(frame, live=self.publish_live)
        if datagram and self.take is not None and not self._timecode_noted:
            self._note_take_start(frame)
        if last_byte_ns is not None:
            self.latencies_ns.append(frame.sent_time_ns - last_byte_ns)
            del self.latencies_ns[:-10000]
        self.frames += 1
        for callback in self.on_frame:
            callback(frame)

    def _note_take_start(self, frame) -> None:
        """The take's first recorded frame: its timecode, in an event the take's reader
        puts into the header's ``timecode.start`` (docs/take-format.md)."""
        self._timecode_noted = True
        self.event(
            {
                "event": "timecode",
                "start": str(frame.timecode),
                "rate": frame.timecode.rate.spelling,
                "source": self.studio.timecode.source,
                "sequence": frame.sequence,
                "studio_time_ns": frame.studio_time_ns,
            }
        )

    def opening_timecode(self):
        """The timecode a take opened now starts at, near enough to name it: a
        ``speed=max`` clock's performance start, else the studio clock now."""
        clock = next((r for r in self.runners if r.is_clock), self.runners[0])
        if not clock.reader.realtime:
            return self.studio.timecode.performance_start
        return self.studio_clock.now()

    def _fallback_clock(self) -> None:
        # When the clock device is unplugged the others keep streaming at rate_hz.
        # While the clock device streams this thread only looks in every 0.1 s (waking at
        # the frame rate would cost a fair part of the bridge's CPU for nothing).
        period = 1.0 / self.studio.rate_hz
        clock = next(r for r in self.runners if r.is_clock)
        wait = 0.1
        failed = ""
        while not self.stopping.wait(wait):
            if time.monotonic_ns() - self._last_clock_ns < 2.5 * period * 1e9:
                wait = 0.1
                continue
            if not clock.reader.realtime:
                continue  # a speed=max source stamps its own time; never mix clocks
            try:
                self.emit(time.monotonic_ns(), from_clock=False)
            except Exception as error:
                # A bug must not end the fallback clock (and with it --seconds): said
                # once per distinct message, as a device's is.
                message = f"internal error: {type(error).__name__}: {error}"
                if message != failed:
                    self.event({"event": "error", "device": "fallback clock", "error": message})
                failed = message
            wait = period

    def _status_loop(self) -> None:
        while not self.stopping.wait(STATUS_INTERVAL_S):
            self.send_status()

    def silent_devices(self) -> list[DeviceState]:
        """Devices that never delivered a record (their last error says why)."""
        return [r.state for r in self.runners if r.state.records == 0]

    def status(self) -> dict:
        devices = []
        for runner in self.runners:
            stats = runner.reader.stats
            devices.append(
                {
                    "name": runner.device.name,
                    "url": runner.device.url,
                    "kind": runner.reader.kind,
                    "connected": runner.state.connected,
                    "connects": runner.state.connects,
                    "failures": runner.state.failures,
                    "last_error": runner.state.last_error[:200],
                    "records": stats.records,
                    "errors": stats.errors,
                    "bytes_skipped": stats.bytes_skipped,
                    "rejected": getattr(stats, "rejected", 0),
                    "merged": runner.state.merged,
                    "over_rate": runner.state.over_rate,
                    "clock": runner.is_clock,
                }
            )
        latencies = sorted(self.latencies_ns[-1000:])
        return {
            "format": STATUS_MAGIC,
            "frames": self.frames,
            "sent": self.publisher.sent,
            "send_errors": self.publisher.send_errors,
            "refused": {**self.refused(), **self.publisher.refused},
            "out_of_order": self.out_of_order,
            "take_error": self.take_error,
            "devices": devices,
            "latency_median_us": latencies[len(latencies) // 2] / 1000 if latencies else None,
            "performers": self.performer_calibrations(),
            "cast": self.cast(),
            "timecode": self.timecode_status(),
        }

    def refused(self) -> dict[str, int]:
        """Non-finite values the assemblers refused, by reason, over every performer."""
        if len(self.assemblers) == 1:
            return dict(self.assembler.refused)
        total: dict[str, int] = {}
        for assembler in self.assemblers:
            for reason, count in assembler.refused.items():
                total[reason] = total.get(reason, 0) + count
        return total

    def timecode_status(self) -> dict:
        """The studio clock in the status: rate, source, ``current``, the label of the
        newest frame (before the first one, the studio clock now), and ``grid``, the
        frame clock receivers lock their ticks to (``common.timecode.FrameGrid``)."""
        current = self.last_timecode
        if current is None:
            current = self.studio_clock.now()
        config = self.studio.timecode
        return {
            "rate": config.rate.spelling,
            "source": config.source,
            "current": str(current),
            "grid": self.studio_clock.grid().to_dict(),
        }

    def send_status(self) -> None:
        data = json.dumps(self.status()).encode("utf-8")
        with contextlib.suppress(OSError):  # nobody listening
            self._status_socket.sendto(data[:60000], (self.studio.address, self.status_port))

    def start(self) -> None:
        # Free-run counts from the moment the bridge starts (reading a BVH performer's
        # calibration for the take header may have taken a while since it was made).
        self.studio_clock.origin_ns = time.monotonic_ns()
        for runner in self.runners:
            runner.start()
        for target in (self._fallback_clock, self._status_loop):
            thread = threading.Thread(target=target, daemon=True, name=f"lucy-{target.__name__}")
            thread.start()
            self._threads.append(thread)

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until stopped (a take's --seconds reached, the source ended, or stop())."""
        return self.stopping.wait(timeout_s)

    def stop(self) -> None:
        self.stopping.set()
        for runner in self.runners:
            if runner.ident is not None:  # started (a bridge may stop before it starts)
                runner.join(timeout=3.0)
        for thread in self._threads:
            thread.join(timeout=1.0)
        self.send_status()
        if self.take is not None:
            self.take.close()
        self.publisher.close()
        self._status_socket.close()
