"""Readers: a parser on a transport, chosen by URL (the URL forms are the user's; each is
registered with its reader in :mod:`bridge.registry`, the one table of devices).

A reader's ``connect()`` opens its transport and sends the device's real set-up; its
``read()`` blocks for at most about 0.1 s and returns the records that arrived;
``updates(records, point_keys)`` turns them into the typed updates of
:mod:`bridge.updates` that the running bridge applies. Every error about a URL quotes
that scheme's form.
"""

from __future__ import annotations

import contextlib
import ipaddress
import threading
import time

import numpy as np

from ..common import urls, wire
from ..common.body import POINT_COUNT, STRAIN_CHANNEL_COUNT
from . import motion as motion_urls
from .devices import adc, fastrak, flock, freed, glove5dt, liberty, vmc
from .samples import CameraRecord
from .transports import TransportError, serial_port, udp
from .updates import (
    CYCLE_END,
    BodyUpdate,
    CameraUpdate,
    CycleEnd,
    PerformanceTime,
    PointUpdate,
    StrainUpdate,
)


class DeviceError(OSError):
    """A device that answered its set-up wrongly (or not at all)."""


# Which device a studio without a configured clock takes as its clock: the lowest rank
# (trackers first, whose cycles are the capture's natural frames; strain last).
CLOCK_RANK_TRACKER, CLOCK_RANK_PERFORMER, CLOCK_RANK_VMC = 0, 1, 2
CLOCK_RANK_CAMERA, CLOCK_RANK_STRAIN = 3, 4


class Reader:
    """One device URL's source. ``spec`` is its registration (:mod:`bridge.registry`).

    ``kind`` is a label for the status datagram and people; nothing compares it: what a
    reader carries is ``yields``, the update types its :meth:`updates` produces."""

    kind = ""
    yields: frozenset[type] = frozenset()
    clock_rank = CLOCK_RANK_STRAIN
    realtime = True  # False: a virtual source that stamps its own capture times
    stations: list[int] = []  # station-keyed points (trackers): the stations read
    default_strain_slots: tuple[int, ...] = ()
    default_point_map: dict[str, str] = {}  # key -> body point name when none is configured
    nominal_cycle_hz: float | None = None  # cycles/s the device sends as set up (None: any)

    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        self.url = url
        self.spec = spec
        self.parser = None
        self.warnings: list[str] = []  # for the runner to report (the device streams on)

    @property
    def scheme(self) -> str:
        return self.spec.scheme

    @property
    def URL_FORM(self) -> str:  # noqa: N802 - the form as every error quotes it
        return self.spec.url_form

    @property
    def stats(self):
        return self.parser.stats

    def connect(self) -> None:
        raise NotImplementedError

    def read(self) -> list:
        raise NotImplementedError

    def updates(self, records: list, point_keys) -> list:
        """The typed updates of ``records`` (``point_keys``: the keys the studio maps to
        body points, for a reader that only works out the poses asked for)."""
        raise NotImplementedError

    def carried_points(self, configured) -> list[int]:
        """The body points this device answers for, given the config's point indices (each
        on one device only; marked lost when the device is)."""
        return sorted(set(configured))

    def close(self) -> None:
        pass

    def cycle_end(self, record) -> bool:
        """Whether ``record`` completes one output cycle of the device (a frame is due)."""
        return True


def camera_state(record: CameraRecord) -> wire.CameraState:
    """A camera record as the wire carries it (a reading that arrived is OK)."""
    return wire.CameraState(
        camera_id=record.camera_id,
        status=wire.STATUS_OK,
        pan=record.pan,
        tilt=record.tilt,
        roll=record.roll,
        position=record.position,
        zoom=record.zoom,
        focus=record.focus,
        user=record.user,
    )


def _stations(url: urls.DeviceUrl, default: str, high: int, form: str) -> list[int]:
    text = url.get("stations", default)
    try:
        stations = sorted({int(s) for s in text.split(",") if s.strip()})
    except ValueError:
        raise urls.UrlError(
            f"{url.text}: stations={text!r} is not a list like 1,2,3 ({form})"
        ) from None
    if not stations or stations[0] < 1 or stations[-1] > high:
        raise urls.UrlError(f"{url.text}: stations={text!r} must be 1..{high} ({form})")
    return stations


class SerialReader(Reader):
    default_baud = 115200
    parity = "none"

    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        if not url.target.strip():
            raise urls.UrlError(f"{url.text}: no device path (expected {self.URL_FORM})")
        self.baud = url.integer("baud", self.default_baud, self.URL_FORM, low=50, high=4_000_000)
        self.port = None

    def connect(self) -> None:
        self.port = serial_port.open_serial(
            self.url.text, self.url.target, self.URL_FORM, baud=self.baud, parity=self.parity
        )
        try:
            self.initialise()
        except Exception:
            self.close()
            raise

    def initialise(self) -> None:
        pass

    def send(self, data: bytes) -> None:
        serial_port.write_all(self.port, data)

    def read(self) -> list:
        return self.parser.feed(serial_port.read_available(self.port))

    def close(self) -> None:
        if self.port is not None:
            with contextlib.suppress(OSError):
                self.port.close()
            self.port = None


class StationReader(SerialReader):
    """A 6-DOF tracker on a serial port: records by station, poses in the transmitter's
    frame, a cycle ending at the last station."""

    kind = "tracker"
    yields = frozenset({PointUpdate, CycleEnd})
    clock_rank = CLOCK_RANK_TRACKER

    def updates(self, records: list, point_keys) -> list:
        out = []
        for record in records:
            status = wire.STATUS_OK if record.status == " " else wire.STATUS_WARNING
            out.append(
                PointUpdate(str(record.station), record.position, record.orientation, status, True)
            )
            # Each completed cycle is a frame, even when a read brought several (a burst
            # after a stall, or a speed=max emulator): none is merged away.
            if self.cycle_end(record):
                out.append(CYCLE_END)
        return out


class StrainReader(SerialReader):
    """A strain-gauge device on a serial port: every record is one cycle."""

    kind = "strain"
    yields = frozenset({StrainUpdate, CycleEnd})
    clock_rank = CLOCK_RANK_STRAIN

    def updates(self, records: list, point_keys) -> list:
        out = []
        for record in records:
            out.append(StrainUpdate(record.values))
            out.append(CYCLE_END)
        return out


class CameraReader(Reader):
    """What the FreeD readers share: every D1 message is one camera reading and cycle."""

    kind = "camera"
    yields = frozenset({CameraUpdate, CycleEnd})
    clock_rank = CLOCK_RANK_CAMERA

    def updates(self, records: list, point_keys) -> list:
        out = []
        for record in records:
            out.append(CameraUpdate(camera_state(record)))
            out.append(CYCLE_END)
        return out


class FastrakReader(StationReader):
    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"baud", "format", "stations", "units", "list"}, self.URL_FORM)
        self.binary = url.choice("format", "binary", ("binary", "ascii"), self.URL_FORM) == "binary"
        self.units = url.choice("units", "in", ("in", "cm"), self.URL_FORM)
        self.stations = _stations(url, "1,2,3,4", fastrak.MAX_STATIONS, self.URL_FORM)
        try:
            self.output_list = fastrak.OutputList.parse(url.get("list", "2,11,1"))
        except fastrak.FastrakError as error:
            raise urls.UrlError(f"{url.text}: list: {error} ({self.URL_FORM})") from None
        self.parser = self._new_parser()
        self._cycle_station = self.stations[-1]
        self._check_at: float | None = None
        # The unit's 120 records a second are shared by its stations: a cycle is one each.
        self.nominal_cycle_hz = fastrak.RECORDS_PER_S / len(self.stations)

    CHECK_AFTER_S = 1.0
    """How long after the set-up the first records are checked against it."""

    def _new_parser(self):
        return fastrak.FastrakParser(
            {s: self.output_list for s in self.stations}, binary=self.binary, units=self.units
        )

    def read(self) -> list:
        records = super().read()
        if self._check_at is not None:
            self._seen.update(r.station for r in records)
            if time.monotonic() >= self._check_at:
                self._check_at = None
                self._check_first_records()
        return records

    def _check_first_records(self) -> None:
        """Say what is wrong when the unit's first second of records does not match the
        set-up: nothing at all, records of another layout (the output list not applied),
        or stations that never report (no sensor in that socket)."""
        stats = self.parser.stats
        arrived = stats.bytes_seen - self._bytes_at_start
        listed = ",".join(str(i) for i in self.output_list.items)
        form = "binary" if self.binary else "ascii"
        if not self._seen:
            if arrived == 0:
                raise DeviceError(
                    f"{self.url.text}: no bytes in {self.CHECK_AFTER_S:.0f} s after the set-up "
                    f"(is a FASTRAK connected, at {self.baud} baud?)"
                )
            raise DeviceError(
                f"{self.url.text}: {arrived} bytes in {self.CHECK_AFTER_S:.0f} s but no record "
                f"of format={form} list={listed} (did the unit apply the output list and "
                "format? another unit or baud rate?)"
            )
        missing = [s for s in self.stations if s not in self._seen]
        if missing:
            self._cycle_station = max(self._seen)
            names = ", ".join(str(s) for s in missing)
            self.warnings.append(
                f"station(s) {names} sent no record in the first {self.CHECK_AFTER_S:.0f} s "
                f"(no sensor in that socket?); cycles now end at station {self._cycle_station}"
            )

    def initialise(self) -> None:
        commands = fastrak.init_commands(
            {s: self.output_list for s in self.stations}, binary=self.binary, units=self.units
        )
        self.send(commands[0])  # stop a unit that is already streaming
        time.sleep(0.05)
        self.port.reset_input_buffer()
        for command in commands[1:]:
            self.send(command)
        stats = self.parser.stats
        self.parser = self._new_parser()
        self.parser.stats = stats
        self._cycle_station = self.stations[-1]
        self._seen: set[int] = set()
        self._bytes_at_start = stats.bytes_seen
        self._check_at = time.monotonic() + self.CHECK_AFTER_S

    def cycle_end(self, record) -> bool:
        return record.station == self._cycle_station


class LibertyReader(StationReader):
    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"baud", "stations", "list", "model"}, self.URL_FORM)
        self.stations = _stations(url, "1,2,3,4,5,6,7,8", liberty.MAX_STATIONS, self.URL_FORM)
        model = url.choice("model", "liberty", tuple(liberty.PREAMBLES), self.URL_FORM)
        try:
            self.items = tuple(int(i) for i in url.get("list", "2,7").split(","))
            self.parser = liberty.LibertyParser(self.items, model=model, stations=self.stations)
        except (ValueError, liberty.LibertyError) as error:
            raise urls.UrlError(f"{url.text}: list: {error} ({self.URL_FORM})") from None
        self.nominal_cycle_hz = liberty.CYCLE_RATE_HZ[model]

    def initialise(self) -> None:
        for command in liberty.init_commands(self.items):
            self.send(command)
            time.sleep(0.01)

    def cycle_end(self, record) -> bool:
        return record.station == self.stations[-1]


class FlockReader(StationReader):
    RESET_HIGH_S = 1.0
    RESET_SETTLE_S = 2.0

    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"baud", "birds", "scale", "mode", "reset", "hemisphere"}, self.URL_FORM)
        self.birds = url.integer("birds", 1, self.URL_FORM, low=1, high=flock.MAX_BIRDS)
        self.scale = int(url.choice("scale", "36", ("36", "72"), self.URL_FORM))
        self.mode = flock.DATA_MODES[
            url.choice(
                "mode",
                "position_quaternion",
                ("position_angles", "position_quaternion"),
                self.URL_FORM,
            )
        ]
        self.reset = url.choice("reset", "1", ("1", "0"), self.URL_FORM) == "1"
        self.hemisphere = url.choice(
            "hemisphere", "forward", tuple(flock.HEMISPHERES), self.URL_FORM
        )
        self.stations = list(range(1, self.birds + 1))
        self.parser = self._new_parser()
        self.rts_reset_done: bool | None = None
        self.nominal_cycle_hz = flock.MEASUREMENT_RATE_HZ  # the set-up leaves it as it is

    def _new_parser(self):
        return flock.FlockParser(
            {a: self.mode for a in self.stations}, scale_in=self.scale, group=self.birds > 1
        )

    def initialise(self) -> None:
        if self.reset:
            self.rts_reset_done = serial_port.pulse_rts(
                self.port, self.RESET_HIGH_S, self.RESET_SETTLE_S
            )
        self.port.reset_input_buffer()
        steps = flock.init_sequence(
            self.birds, self.mode, scale_in=self.scale, hemisphere=self.hemisphere
        )
        if self.birds == 1:
            # One bird alone: no auto-configuration and no group mode, just its mode.
            scale_word = 1 if self.scale == 72 else 0
            steps = [
                (self.mode.command, 0.0),
                (flock.change_value(flock.PARAM_POSITION_SCALING, scale_word, 0), 0.0),
                (flock.CMD_STREAM, 0.0),
            ]
        for data, pause in steps:
            self.send(data)
            if pause:
                time.sleep(pause)
        stats = self.parser.stats
        self.parser = self._new_parser()
        self.parser.stats = stats

    def cycle_end(self, record) -> bool:
        return record.station == self.stations[-1]


class Glove5dtReader(StrainReader):
    default_baud = 19200
    default_strain_slots = (4, 5, 6, 7, -1)  # right hand; little finger shares ring's slot

    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"baud", "checksum", "frame_length"}, self.URL_FORM)
        checksum = url.choice("checksum", "sum", glove5dt.CHECKSUMS, self.URL_FORM)
        frame_length = int(url.choice("frame_length", "9", ("9", "10"), self.URL_FORM))
        self.parser = glove5dt.Glove5dtParser(checksum=checksum, frame_length=frame_length)
        self.info = b""

    def _expect(self, count: int, what: str, timeout_s: float = 1.0) -> bytes:
        deadline = time.monotonic() + timeout_s
        data = b""
        while len(data) < count and time.monotonic() < deadline:
            data += self.port.read(count - len(data))
        if len(data) < count:
            raise DeviceError(
                f"{self.url.text}: no {what} from the glove ({len(data)} of {count} bytes in "
                f"{timeout_s} s; is it a 5DT Data Glove 5 at {self.baud} baud?)"
            )
        return data

    def initialise(self) -> None:
        self.send(b"C")  # a streaming glove stops streaming on any command
        time.sleep(0.05)
        self.port.reset_input_buffer()
        self.send(b"A")
        reply = self._expect(1, "reply to A (init)")
        if reply[0] != glove5dt.INIT_REPLY:
            raise DeviceError(
                f"{self.url.text}: glove answered A with 0x{reply[0]:02X}; expected 0x55"
            )
        self.send(b"G")
        self.info = self._expect(32, "info block")
        if not self.info.startswith(b"BR"):
            raise DeviceError(
                f"{self.url.text}: info block starts {self.info[:2]!r}; expected b'BR'"
            )
        self.send(b"D")


class AdcReader(StrainReader):
    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"baud", "channels", "full_scale"}, self.URL_FORM)
        channels = url.integer("channels", 9, self.URL_FORM, low=1, high=64)
        full_scale = url.number("full_scale", 1023.0, self.URL_FORM, low=1e-9)
        self.parser = adc.AdcParser(channels, full_scale)
        self.default_strain_slots = tuple(
            i if i < STRAIN_CHANNEL_COUNT else -1 for i in range(channels)
        )


class FreedSerialReader(CameraReader, SerialReader):
    default_baud = 38400
    parity = "odd"

    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"baud", "camera"}, self.URL_FORM)
        self.parser = freed.FreedParser(url.integer("camera", 255, self.URL_FORM, low=0, high=255))


class UdpReader(Reader):
    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        self.host, self.port_number = url.host_port(self.URL_FORM)
        try:
            ipaddress.ip_address(self.host)
        except ValueError:
            # Checked now, not at the first connect: a host name would only fail there,
            # retried for ever while the studio runs without the device.
            raise urls.UrlError(
                f"{url.text}: {self.host!r} is not an IP address to listen on "
                f"(expected {self.URL_FORM}; 0.0.0.0 listens on every interface)"
            ) from None
        self.socket = None

    def connect(self) -> None:
        self.socket = udp.open_receiver(self.url.text, self.host, self.port_number, self.URL_FORM)

    def receive(self) -> bytes | None:
        try:
            data, _ = self.socket.recvfrom(udp.MAX_DATAGRAM)
        except TimeoutError:
            return None
        except OSError as error:
            raise TransportError(f"{self.url.text}: receive failed: {error}") from None
        return data

    def close(self) -> None:
        if self.socket is not None:
            self.socket.close()
            self.socket = None


class FreedUdpReader(CameraReader, UdpReader):
    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known({"camera"}, self.URL_FORM)
        self.parser = freed.FreedParser(url.integer("camera", 255, self.URL_FORM, low=0, high=255))

    def read(self) -> list:
        data = self.receive()
        # One datagram is one video frame's reading, at most one record (see
        # FreedParser.feed_datagram): a datagram stuffed with messages is not many frames.
        return [] if data is None else self.parser.feed_datagram(data)


class VmcUdpReader(UdpReader):
    """A VMC (OSC) sender: tracker poses by serial, humanoid bone poses, blend shapes as
    strain; one cycle per datagram's frame. Poses arrive in studio frame (Blender axes)."""

    kind = "vmc"
    yields = frozenset({PointUpdate, StrainUpdate, CycleEnd})
    clock_rank = CLOCK_RANK_VMC
    default_strain_slots = tuple(range(STRAIN_CHANNEL_COUNT))
    # A VMC sender names trackers after the body points (as emulated) or sends the
    # humanoid bones (Hips, Head, LeftHand...): both map by default.
    default_point_map = vmc.DEFAULT_POINTS

    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        url.check_known(set(), self.URL_FORM)
        self.parser = vmc.VmcParser()

    def read(self) -> list:
        data = self.receive()
        return [] if data is None else self.parser.feed_datagram(data)

    def updates(self, packets: list, point_keys) -> list:
        out = []
        ok = wire.STATUS_OK
        for packet in packets:
            for serial_name, tracker in packet.trackers.items():
                out.append(
                    PointUpdate(serial_name, tracker.position, tracker.orientation, ok, False)
                )
            if packet.bones and any(k in packet.bones for k in point_keys):
                # Points named after humanoid bones (Hips, LeftHand...): world poses by
                # forward kinematics through the bones' local poses (only when asked for),
                # each checked against the working range as assembled.
                assembled = vmc.assembled_poses(packet, self.parser.plausibility)
                for bone, (position, orientation) in assembled.items():
                    out.append(PointUpdate(bone, position, orientation, ok, False))
            if packet.blend:
                values = [packet.blend.get(f"strain{i}", 0.0) for i in range(STRAIN_CHANNEL_COUNT)]
                out.append(StrainUpdate(values))
            out.append(CYCLE_END)
        return out


class VirtualStats:
    """Counts for sources that are not parsers (sim:// and bvh://)."""

    def __init__(self) -> None:
        self.records = 0
        self.errors = 0
        self.bytes_skipped = 0
        self.bytes_seen = 0
        self.rejected = 0
        self.details: dict[str, int] = {}


class _BatchAhead:
    """One batch of a virtual performer sampled on a daemon thread (a daemon: a bridge
    that stops, or a process that exits, never waits for it). :meth:`wait` gives the
    samples, or None when sampling failed (the caller samples again, and sees why)."""

    def __init__(self, first: int, sample) -> None:
        self.first = first
        self._samples = None
        self._done = threading.Event()
        threading.Thread(
            target=self._run, args=(sample,), name="lucy-sim-batch", daemon=True
        ).start()

    def _run(self, sample) -> None:
        try:
            self._samples = sample()
        except Exception:
            self._samples = None
        finally:
            self._done.set()

    def wait(self):
        self._done.wait()
        return self._samples


class PerformerReader(Reader):
    """``sim://`` and ``bvh://`` performers (and ``sim://camera``), sampled at their rate:
    in real time by default, as fast as possible with ``speed=max``."""

    BATCH = 32

    def __init__(self, url: urls.DeviceUrl, spec) -> None:
        super().__init__(url, spec)
        self.motion = None
        if url.scheme == "sim" and url.target == "camera":  # the camera operator
            self.kind = "camera"
            self.yields = frozenset({CameraUpdate, PerformanceTime, CycleEnd})
            self.clock_rank = CLOCK_RANK_CAMERA
        else:
            self.kind = "performer"
            self.yields = frozenset({BodyUpdate, StrainUpdate, PerformanceTime, CycleEnd})
            self.clock_rank = CLOCK_RANK_PERFORMER
            self.default_strain_slots = tuple(range(9))
        self.parser = None
        self._stats = VirtualStats()
        self._k = 0
        self._start = None
        self._batch = None
        self._batch_k = -1
        self._next: _BatchAhead | None = None  # the batch sampled ahead, in real time
        self.time_s = 0.0

    @property
    def stats(self):
        return self._stats

    @property
    def realtime(self) -> bool:
        if self.motion is None:  # not opened yet (a BVH file can take a while to load)
            return self.url.get("speed", "1") != "max"
        return bool(getattr(self.motion, "realtime", True))

    def carried_points(self, configured) -> list[int]:
        # A performer carries every body point; the camera operator what is configured.
        if BodyUpdate in self.yields:
            return list(range(POINT_COUNT))
        return super().carried_points(configured)

    def open(self) -> None:
        """Open the motion (once), leaving the performance's clock alone: what asking for
        its calibration needs while it may already be streaming."""
        if self.motion is None:
            try:
                self.motion = motion_urls.open_motion(self.url.text)
            except (ValueError, OSError) as error:
                raise urls.UrlError(f"{self.url.text}: {error}") from None

    def connect(self) -> None:
        """Open the motion and (re)start the performance from its beginning."""
        self.open()
        self._start = time.monotonic()
        self._k = 0
        self._batch = None

    def read(self) -> list:
        """The next sample (one per call), as ``(time_s, samples, index)``."""
        rate = self.motion.rate_hz
        t = self._k / rate
        duration = getattr(self.motion, "duration_s", None)
        if duration is not None and t > duration:
            raise EOFError(f"{self.url.text}: the performance ended at {duration:.2f} s")
        batch_index = self._k % self.BATCH
        if self._batch is None or (batch_index == 0 and self._batch_k != self._k):
            self._batch = self._batch_at(self._k, duration)
            self._batch_k = self._k
        if self.realtime:
            delay = self._start + t - time.monotonic()
            if delay > 0.1:
                time.sleep(0.1)
                return []
            if delay > 0:
                time.sleep(delay)
        self._k += 1
        self.time_s = t
        self._stats.records += 1
        return [(t, self._batch, batch_index)]

    def _batch_at(self, k: int, duration: float | None):
        """The samples of frames ``k .. k + BATCH - 1``. In real time the batch after it
        is sampled meanwhile on a worker thread: a batch costs about a frame's time (more
        beside the other threads), and sampled on this thread at its first frame's time it
        made that frame tens of ms late every BATCH frames."""
        pending, self._next = self._next, None
        batch = pending.wait() if pending is not None and pending.first == k else None
        if batch is None:
            batch = self._sample(k, duration)
        if self.realtime:
            after = k + self.BATCH
            self._next = _BatchAhead(after, lambda: self._sample(after, duration))
        return batch

    def _sample(self, k: int, duration: float | None):
        times = (k + np.arange(self.BATCH)) / self.motion.rate_hz
        if duration is not None:  # the last batch must not ask past the end
            times = np.minimum(times, duration)
        return self.motion.sample(times)

    def updates(self, records: list, point_keys) -> list:
        out = []
        realtime = self.realtime
        for t, samples, i in records:
            if not realtime:
                # As fast as possible: frames are stamped with the performance's own clock.
                out.append(PerformanceTime(t))
            if BodyUpdate in self.yields:
                out.append(
                    BodyUpdate(samples.positions[i], samples.orientations[i], samples.valid[i])
                )
                out.append(StrainUpdate(samples.strain[i]))
            else:
                out.append(CameraUpdate(camera_state(samples.record(i, self.motion.camera_id))))
            out.append(CYCLE_END)
        return out

    def calibration(self) -> dict | None:
        try:
            return self.motion.calibration()
        except (AttributeError, NotImplementedError):
            return None
