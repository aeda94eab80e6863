"""The live receiver: a daemon thread that drains a UDP socket of wire frames (v2, or v1
from an older bridge), counts them exactly, keeps the newest in a ring for time
alignment, and optionally records them.

See the package docstring (:mod:`lucy_live.addon.live`) for the API as the Blender tick
uses it. The thread touches only the socket, its own state (under one lock) and the take
file; never bpy.
"""

from __future__ import annotations

import contextlib
import ipaddress
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from ...common import wire
from ...common.body import BODY_POINTS
from ...common.plausibility import MAX_TIME_JUMP_NS
from ...common.sequence import DEFAULT_WINDOW, Arrival, SequenceCounter
from ...common.take import TakeWriter
from .sample import (
    DEFAULT_CAPACITY,
    DEFAULT_HORIZON_S,
    FrameRing,
    LiveCamera,
    LiveSample,
    interpolate_cameras,
    interpolate_frames,
)
from .stats import (
    DEFAULT_LOST_AFTER_S,
    DEFAULT_STALE_AFTER_S,
    Count,
    Health,
    LatencyWindow,
    LinkStats,
    SlidingCounts,
    arrival_minus_capture_ns,
    percentile_ms,
    recent_latencies,
    studio_clock_offset_ms,
)

DEFAULT_ADDRESS: Final = "127.0.0.1"
DEFAULT_RECEIVE_BUFFER: Final = 4 << 20  # about 10 s of 392-byte (wire v2) frames at 1 kHz
RECEIVE_SIZE: Final = 65536  # any UDP datagram fits, so an oversized one is seen and counted
BURST: Final = 512  # datagrams drained per wake-up before the stop flag is looked at again
CLOCK_SAME_MACHINE: Final = "same-machine"
CLOCK_FOLLOW: Final = "follow"
STOP_TIMEOUT_S: Final = 5.0
FOLLOW_REFRESH_NS: Final = 100_000_000  # the follow clock's offset is re-estimated at 10 Hz
RECORDER_NAME: Final = "lucy-live add-on live receiver"
MAX_PERFORMERS: Final = 16
"""The most performers the receiver keeps a ring for (a studio has a few). Frames of a
further performer id are refused and counted as malformed, so a flood of ever-new ids
holds at most 16 rings of ``ring_capacity`` frames (about 20 MB at the default 1024)."""


class LiveReceiverError(OSError):
    """The receiver cannot do what was asked (bind the port, start twice, record twice)."""


@dataclass(frozen=True)
class RecordingSummary:
    """What :meth:`LiveReceiver.stop_recording` closed: the take and its frame count."""

    path: Path
    frames: int
    errors: int  # frames received while recording that are not in the take
    failure: str = ""  # why the recording stopped writing ("" when it never did)


class LiveReceiver:
    """Receives wire frames (v2 or v1) on ``address:port`` (UDP) in a daemon thread.

    ``port`` 0 binds a free port (read it back from :attr:`port`). ``multicast_group``
    (e.g. ``"239.255.76.67"``) joins that group on ``interface`` and binds the group
    address (several receivers on one machine may then share the port); otherwise the
    socket binds ``address`` exclusively. ``receive_buffer_bytes`` is asked for as
    SO_RCVBUF; :attr:`receive_buffer_bytes` says what the operating system granted.

    The ring keeps at most ``ring_capacity`` frames and none older than ``horizon_s``
    seconds of capture time before the newest. ``sequence_window`` is how far back (in
    sequence numbers) a late frame can still fill a gap. ``stale_after_s`` and
    ``lost_after_s`` grade the per-point health in :meth:`stats`.

    ``clock`` says how local time maps to the bridge's capture clock in
    :meth:`capture_time_for`: :data:`CLOCK_SAME_MACHINE` (default) takes them to be the
    same clock, which holds when the bridge runs on this machine (both use
    ``time.monotonic_ns()``); :data:`CLOCK_FOLLOW` estimates the offset from the frames of
    the last second (the smallest arrival - capture), for a bridge on another machine or a
    ``speed=max`` source whose capture times run ahead of the wall.

    A receiver is started once: :meth:`start`, then :meth:`stop` (idempotent; closes the
    socket and joins the thread). Also a context manager.
    """

    def __init__(
        self,
        port: int = wire.DEFAULT_PORT,
        *,
        address: str = DEFAULT_ADDRESS,
        multicast_group: str | None = None,
        interface: str = "0.0.0.0",
        receive_buffer_bytes: int = DEFAULT_RECEIVE_BUFFER,
        ring_capacity: int = DEFAULT_CAPACITY,
        horizon_s: float = DEFAULT_HORIZON_S,
        sequence_window: int = DEFAULT_WINDOW,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
        lost_after_s: float = DEFAULT_LOST_AFTER_S,
        clock: str = CLOCK_SAME_MACHINE,
    ) -> None:
        if clock not in (CLOCK_SAME_MACHINE, CLOCK_FOLLOW):
            raise ValueError(f"clock must be {CLOCK_SAME_MACHINE!r} or {CLOCK_FOLLOW!r}: {clock!r}")
        if multicast_group is not None and not ipaddress.ip_address(multicast_group).is_multicast:
            raise ValueError(f"multicast_group {multicast_group!r} is not a multicast address")
        self.address = multicast_group or address
        self.requested_port = port
        self.multicast_group = multicast_group
        self.interface = interface
        self.requested_receive_buffer = receive_buffer_bytes
        self.stale_after_s = stale_after_s
        self.lost_after_s = lost_after_s
        self.clock = clock
        self.port = port
        self.receive_buffer_bytes = 0

        self._lock = threading.Lock()  # everything the thread and the callers share
        self._record_lock = threading.Lock()  # the take writer: one record at a time
        self._lifecycle_lock = threading.Lock()
        self._socket: socket.socket | None = None
        self._wake_read: socket.socket | None = None
        self._wake_write: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._started = False

        self._sequence = SequenceCounter(sequence_window)
        # One ring and one health record per performer id (frames of several performers
        # arrive interleaved on one stream); a rig reads its own performer's ring only.
        self._ring_capacity = ring_capacity
        self._too_many_performers = False  # said once
        self._studio_offset_ns: int | None = None  # newest frame's studio - capture time
        self._studio_candidate_ns: int | None = None  # a suspect new offset, to confirm
        self._horizon_s = horizon_s
        self._rings: dict[int, FrameRing] = {}
        self._healths: dict[int, Health] = {}
        self._frames_by_performer: dict[int, int] = {}
        self._newest_frame: wire.Frame | None = None
        self._counts = SlidingCounts()
        self._latency = LatencyWindow()
        self._malformed = 0
        self._applied = 0
        self._internal_errors = 0
        self._receive_errors = 0
        self._last_error = ""
        self._newest_arrival_ns: int | None = None
        self._sender: str | None = None  # the host the stream's frames come from
        self._follow_offset_ns: int | None = None
        self._follow_estimated_ns: int | None = None

        self._writer: TakeWriter | None = None
        self._recorded = 0
        self._recording_errors = 0
        self._recording_failure = ""

    # ----------------------------------------------------------------------------------
    # Lifecycle

    def start(self) -> LiveReceiver:
        """Bind the socket and start the thread. Raises :class:`LiveReceiverError` when
        the port cannot be bound (in use, or not an address of this machine)."""
        with self._lifecycle_lock:
            if self._started:
                raise LiveReceiverError("this LiveReceiver was already started; make a new one")
            self._started = True
            self._socket = self._open_socket()
            self._wake_read, self._wake_write = socket.socketpair()
            self._wake_read.setblocking(False)
            self._thread = threading.Thread(
                target=self._run, name=f"lucy-live-receiver-{self.port}", daemon=True
            )
            self._thread.start()
        return self

    def _open_socket(self) -> socket.socket:
        family = socket.AF_INET6 if ":" in self.address else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            with contextlib.suppress(OSError):  # a refused size is reported, not fatal
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.requested_receive_buffer)
            self.receive_buffer_bytes = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
            if self.multicast_group is not None:
                # Several receivers on one machine (Blender and `lucy-bridge monitor`) may
                # share a group's port; a unicast port stays exclusive so that a second
                # receiver fails loudly instead of silently stealing the frames.
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                try:
                    sock.bind((self.multicast_group, self.requested_port))
                except OSError:  # Windows cannot bind a group address
                    sock.bind(("", self.requested_port))
                membership = struct.pack(
                    "4s4s",
                    socket.inet_aton(self.multicast_group),
                    socket.inet_aton(self.interface),
                )
                sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
            else:
                sock.bind((self.address, self.requested_port))
            sock.setblocking(False)
        except OSError as error:
            sock.close()
            raise LiveReceiverError(
                f"cannot receive frames on {self.address}:{self.requested_port}: {error}"
            ) from error
        self.port = sock.getsockname()[1]
        return sock

    @property
    def running(self) -> bool:
        thread = self._thread
        return thread is not None and thread.is_alive()

    def stop(self) -> None:
        """Stop the thread, close the socket (the port is free again) and close any
        recording. Safe to call more than once, and before :meth:`start`."""
        with self._lifecycle_lock:
            self._stopping.set()
            thread, self._thread = self._thread, None
            if self._wake_write is not None:
                with contextlib.suppress(OSError):
                    self._wake_write.send(b"\0")
            if thread is not None:
                # The thread wakes at once; the bound only matters if a take's fsync hangs
                # (a dead network drive), and unregistering must not hang with it.
                thread.join(timeout=STOP_TIMEOUT_S)
            for sock in (self._socket, self._wake_read, self._wake_write):
                if sock is not None:
                    sock.close()
            self._socket = self._wake_read = self._wake_write = None
        self.stop_recording()

    def __enter__(self) -> LiveReceiver:
        if not self._started:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ----------------------------------------------------------------------------------
    # The thread

    def _run(self) -> None:
        sock, wake = self._socket, self._wake_read
        buffer = bytearray(RECEIVE_SIZE)
        view = memoryview(buffer)
        while not self._stopping.is_set():
            try:
                ready, _, _ = select.select([sock, wake], [], [])
            except (OSError, ValueError) as error:
                self._note_error(f"select: {error}")
                return
            if wake in ready or self._stopping.is_set():
                return
            for _ in range(BURST):
                try:
                    size, sender = sock.recvfrom_into(buffer)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError as error:
                    # e.g. Windows reports an ICMP port-unreachable as a reset: not fatal.
                    with self._lock:
                        self._receive_errors += 1
                    self._note_error(f"receive: {error}")
                    continue
                arrival_ns = time.monotonic_ns()
                arrival_studio_ns = time.time_ns()  # this machine's realtime (PTP/NTP) clock
                try:
                    self._take(bytes(view[:size]), arrival_ns, arrival_studio_ns, sender[0])
                except Exception as error:
                    # A bug must not end the thread: the link keeps running, visibly.
                    with self._lock:
                        self._internal_errors += 1
                    self._note_error(f"internal error: {type(error).__name__}: {error}")

    def _studio_suspect(self, frame: wire.Frame) -> bool:
        """Whether ``frame``'s studio time is implausible for this stream (under the lock):
        the studio clock minus the capture clock is nearly constant for a stream, so a
        frame whose offset differs from the newest frame's by more than
        :data:`~...common.plausibility.MAX_TIME_JUMP_NS` (60 s) is held as a suspect, as a
        sequence jump is; a second frame with the same new offset confirms it (a studio
        clock re-jammed, another bridge) and is taken. One suspect offset is remembered."""
        if frame.studio_time_ns is None or self._studio_offset_ns is None:
            return False
        offset = frame.studio_time_ns - frame.capture_time_ns
        if abs(offset - self._studio_offset_ns) <= MAX_TIME_JUMP_NS:
            return False
        candidate, self._studio_candidate_ns = self._studio_candidate_ns, offset
        return candidate is None or abs(offset - candidate) > MAX_TIME_JUMP_NS

    def _note_error(self, message: str) -> None:
        with self._lock:
            self._last_error = message[:300]

    def _take(
        self,
        datagram: bytes,
        arrival_ns: int,
        arrival_studio_ns: int | None = None,
        sender: str | None = None,
    ) -> None:
        """Decode, count and keep one datagram from ``sender`` (its host). A datagram
        that does not decode (the wire's checks, the shared plausibility limits
        included) and a frame the sequence counter holds as a suspect (numbers or times
        beyond plausibility) are counted as malformed and dropped."""
        try:
            frame = wire.decode(datagram)
        except Exception:  # WireError, or anything a hostile datagram provokes
            with self._lock:
                self._malformed += 1
                self._counts.add(Count.MALFORMED, arrival_ns)
            return
        with self._lock:
            if self._studio_suspect(frame):  # before the counter: a forgery changes nothing
                self._malformed += 1
                self._counts.add(Count.MALFORMED, arrival_ns)
                return
            arrival, key, skipped = self._sequence.classify(
                frame.sequence, frame.capture_time_ns, frame.sent_time_ns
            )
            counts = self._counts
            if arrival is Arrival.SUSPECT:
                self._malformed += 1
                counts.add(Count.MALFORMED, arrival_ns)
                return
            if frame.performer not in self._rings and len(self._rings) >= MAX_PERFORMERS:
                self._malformed += 1
                counts.add(Count.MALFORMED, arrival_ns)
                if not self._too_many_performers:
                    self._too_many_performers = True
                    self._last_error = (  # under the lock already (_note_error takes it)
                        f"performer {frame.performer}: more than {MAX_PERFORMERS} performers "
                        "on the stream; frames of further performers are refused"
                    )
                return
            if sender is not None and (self._sender is None or arrival is Arrival.RESTART):
                self._sender = sender
            counts.add(Count.RECEIVED, arrival_ns)
            if skipped:
                counts.add(Count.LOST, arrival_ns, skipped)
            if arrival is Arrival.RESTART:
                for ring in self._rings.values():
                    ring.clear()
            performer = frame.performer
            ring = self._rings.get(performer)
            if ring is None:
                ring = self._rings[performer] = FrameRing(self._ring_capacity, self._horizon_s)
                self._healths[performer] = Health()
            if arrival in (Arrival.NEWEST, Arrival.RESTART):
                if frame.studio_time_ns is not None:
                    self._studio_offset_ns = frame.studio_time_ns - frame.capture_time_ns
                    self._studio_candidate_ns = None
                counts.add(Count.IN_ORDER, arrival_ns)
                self._healths[performer].update(frame, arrival_ns)
                self._newest_arrival_ns = arrival_ns
                self._newest_frame = frame
            elif arrival is Arrival.LATE:
                counts.add(Count.LATE, arrival_ns)
            elif arrival is Arrival.REPEATED:
                counts.add(Count.REPEATED, arrival_ns)
                return
            else:
                counts.add(Count.TOO_OLD, arrival_ns)
                return
            self._frames_by_performer[performer] = self._frames_by_performer.get(performer, 0) + 1
            ring.insert(key, frame)
            self._latency.add(arrival_ns, frame, arrival_studio_ns)
        self._record(datagram)

    def _record(self, datagram: bytes) -> None:
        with self._record_lock:
            writer = self._writer
            if writer is None:
                return
            if self._recording_failure:  # the take ends where the disk refused it
                self._recording_errors += 1
                return
            try:
                writer.append_frame(datagram)
                self._recorded += 1
            except OSError as error:  # disk full: stop writing, count, keep receiving
                self._recording_errors += 1
                self._fail_recording(writer, error)

    def _fail_recording(self, writer: TakeWriter, error: OSError) -> None:
        """The first write the disk refused: the take keeps its whole records (the writer
        cut the failed one back) and takes no more; every frame after is counted."""
        self._recording_failure = (
            f"{writer.path}: {error.strerror or error}: the recording stopped after "
            f"{self._recorded} frames (they stay readable); the stream goes on"
        )
        self._note_error(f"recording {self._recording_failure}")

    def record_event(self, event: dict) -> None:
        """Append a JSON event to the take being recorded (nothing when not recording or
        after the recording failed; a refused write fails the recording, as a frame's)."""
        with self._record_lock:
            writer = self._writer
            if writer is None or self._recording_failure:
                return
            try:
                writer.append_event(event)
            except OSError as error:
                self._fail_recording(writer, error)

    @property
    def recording_failure(self) -> str:
        """Why the recording stopped writing (the take, the reason, the frames it holds),
        or "" while it writes (or when not recording)."""
        return self._recording_failure

    # ----------------------------------------------------------------------------------
    # Recording

    def start_recording(self, path: str | Path, header: dict | None = None) -> Path:
        """Append every frame received from now on (in-order and late ones, each once, as
        the raw datagram) to a new take file at ``path``, written by the bridge's own
        crash-safe :class:`lucy_live.common.take.TakeWriter` on the receiver thread.

        The take header has the bridge's fields this side knows (``point_names``,
        ``wire_version``, ``rate_hz`` as measured from the ring or None, ``performers``
        empty, ``studio_source`` naming this receiver), updated with ``header`` (e.g. the
        ``lens`` calibration and ``performers`` profiles the .blend holds). Frames are in
        arrival order (a late frame after newer ones; ``take_io`` sorts by capture time).
        Raises :class:`lucy_live.common.take.TakeError` (a take is never overwritten), an
        ``OSError``, or
        :class:`LiveReceiverError` when already recording.
        """
        path = Path(path)
        with self._lock:
            ring = self._rings.get(0) or next(iter(self._rings.values()), FrameRing())
            span_ns = ring.capture_span_ns()
            rate_hz = (len(ring) - 1) / (span_ns / 1e9) if span_ns > 0 else None
        fields = {
            "point_names": list(BODY_POINTS),
            "wire_version": wire.VERSION,
            "rate_hz": rate_hz,
            "performers": {},
            "studio_source": f"{RECORDER_NAME} on udp://{self.address}:{self.port}",
            "recorded_by": RECORDER_NAME,
            **(header or {}),
        }
        with self._record_lock:
            if self._writer is not None:
                raise LiveReceiverError(f"already recording to {self._writer.path}")
            self._writer = TakeWriter(path, fields)
            self._recorded = 0
            self._recording_errors = 0
            self._recording_failure = ""
        return path

    def stop_recording(self) -> RecordingSummary | None:
        """Close the take (fsync'd); returns what it holds (with the failure, if the disk
        refused a write or the closing fsync), or None when not recording."""
        with self._record_lock:
            writer, self._writer = self._writer, None
            if writer is None:
                return None
            writer.close()  # never raises: a failed closing fsync is kept in writer.failed
            if writer.failed is not None and not self._recording_failure:
                self._fail_recording(writer, writer.failed)
            return RecordingSummary(
                writer.path, self._recorded, self._recording_errors, self._recording_failure
            )

    @property
    def recording(self) -> bool:
        return self._writer is not None

    # ----------------------------------------------------------------------------------
    # What the tick asks

    def note_applied(self, count: int = 1) -> None:
        """Count frames the caller applied to the scene (for ``applied_per_s``)."""
        now = time.monotonic_ns()
        with self._lock:
            self._applied += count
            self._counts.add(Count.APPLIED, now, count)

    @property
    def sender(self) -> str | None:
        """The host (address) the stream comes from: the sender of its first frame (of
        the newest stream after a restart), or None before any; the bridge's status
        datagrams are accepted from this host only
        (:class:`.bridge_status.BridgeStatusListener`'s ``source``)."""
        return self._sender

    def newest(self) -> wire.Frame | None:
        """The newest frame received, of any performer (do not modify it), or None."""
        with self._lock:
            return self._newest_frame

    def seconds_since_newest(self, now_ns: int | None = None) -> float | None:
        """Seconds (this machine's monotonic clock) since the newest frame arrived, or None
        before the first (cheap: the tick asks)."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        arrival = self._newest_arrival_ns
        return None if arrival is None else (now - arrival) / 1e9

    def newest_of(self, performer: int) -> wire.Frame | None:
        """The newest frame of ``performer`` held (do not modify it), or None."""
        with self._lock:
            ring = self._rings.get(performer)
            return None if ring is None else ring.newest

    def frames_of_after(self, performer: int, capture_time_ns: int | None) -> list[wire.Frame]:
        """``performer``'s frames held that were captured after ``capture_time_ns`` (ns,
        the bridge's capture clock; None: all held, at most the ring's two seconds),
        oldest first (do not modify them): what a consumer that must see every frame
        reads, however seldom it is called."""
        with self._lock:
            ring = self._rings.get(performer)
            return [] if ring is None else ring.captured_after(capture_time_ns)

    def studio_span(self, performer: int = 0) -> tuple[int, int] | None:
        """(oldest, newest) studio times (ns since the Unix epoch) of ``performer``'s frames
        held, or None without any (or without studio times: a v1 bridge)."""
        with self._lock:
            ring = self._rings.get(performer)
            return None if ring is None else ring.studio_span()

    def performers(self) -> dict[int, int]:
        """Performer id -> frames received with it (in-order and late), since the start."""
        with self._lock:
            return dict(self._frames_by_performer)

    def capture_time_for(self, delay_s: float = 0.0, now_ns: int | None = None) -> int:
        """The bridge capture time (ns) to show now: local ``time.monotonic_ns()`` (or
        ``now_ns``) minus ``delay_s`` seconds, mapped per the ``clock`` mode (see the
        class docstring). Without frames in the last second a follow clock maps 1:1."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        target = now - round(delay_s * 1e9)
        if self.clock == CLOCK_FOLLOW:
            offset = self._follow_offset(now)
            if offset is not None:
                target -= offset
        return target

    def _follow_offset(self, now_ns: int) -> int | None:
        # The tick asks several times a frame; a scan of the latency window each time
        # would cost the main thread for an estimate that changes slowly.
        estimated = self._follow_estimated_ns
        if estimated is None or not 0 <= now_ns - estimated < FOLLOW_REFRESH_NS:
            with self._lock:
                samples = self._latency.copy()
            self._follow_offset_ns = arrival_minus_capture_ns(samples, now_ns)
            self._follow_estimated_ns = now_ns
        return self._follow_offset_ns

    def sample_at(self, capture_time_ns: int, performer: int = 0) -> LiveSample | None:
        """``performer``'s frame at a bridge capture time (ns), interpolated between the
        two ring frames that bracket it (see :func:`.sample.interpolate_frames`); None when
        no frame of that performer has arrived yet."""
        with self._lock:
            ring = self._rings.get(performer)
            bracket = None if ring is None else ring.bracket(capture_time_ns)
        if bracket is None:
            return None
        before, after, fraction, clamped = bracket
        return interpolate_frames(before, after, fraction, capture_time_ns, clamped=clamped)

    def sample_at_studio(self, studio_time_ns: int, performer: int = 0) -> LiveSample | None:
        """``performer``'s frame at a studio time (ns since the Unix epoch, the clock wire
        v2 frames carry and every machine shares through PTP/NTP), found and interpolated
        by studio time, so that two receivers holding the same frames give the same sample
        whatever their monotonic clocks. Its ``capture_time_ns`` is the bridge capture
        time interpolated alike. None without frames of that performer or without studio
        times (a v1 bridge: use :meth:`sample_at`)."""
        with self._lock:
            ring = self._rings.get(performer)
            bracket = None if ring is None else ring.bracket_studio(studio_time_ns)
        if bracket is None:
            return None
        before, after, fraction, clamped = bracket
        capture = before.capture_time_ns + round(
            fraction * (after.capture_time_ns - before.capture_time_ns)
        )
        return interpolate_frames(
            before, after, fraction, capture, clamped=clamped, studio_time_ns=studio_time_ns
        )

    def camera_at(self, capture_time_ns: int, performer: int = 0) -> LiveCamera | None:
        """The studio camera alone at a bridge capture time (ns), interpolated as in
        :meth:`sample_at` (the tick takes the camera pose and the lens at their own
        delays; interpolating the whole body for them would be wasted)."""
        with self._lock:
            ring = self._rings.get(performer)
            bracket = None if ring is None else ring.bracket(capture_time_ns)
        return _camera_of(bracket, capture_time_ns)

    def camera_at_studio(self, studio_time_ns: int, performer: int = 0) -> LiveCamera | None:
        """The studio camera alone at a studio time (ns since the Unix epoch), as
        :meth:`sample_at_studio` finds frames; ``pose_time_ns`` is the capture time."""
        with self._lock:
            ring = self._rings.get(performer)
            bracket = None if ring is None else ring.bracket_studio(studio_time_ns)
        if bracket is None:
            return None
        before, after, fraction, _clamped = bracket
        capture = before.capture_time_ns + round(
            fraction * (after.capture_time_ns - before.capture_time_ns)
        )
        return _camera_of(bracket, capture)

    def sample_now(
        self,
        body_delay_s: float = 0.0,
        camera_delay_s: float | None = None,
        lens_delay_s: float | None = None,
        now_ns: int | None = None,
    ) -> LiveSample | None:
        """What to show now: the body at now minus ``body_delay_s``, the camera pose at now
        minus ``camera_delay_s`` (default: the body's) and zoom and focus at now minus
        ``lens_delay_s`` (default: the camera's), all seconds, each mapped to the capture
        clock by :meth:`capture_time_for`. None when no frame has arrived yet.

        Why separate delays: the studio's video path, the camera head's encoders and the
        lens's encoders each lag by their own amount; the CG must match the picture.
        """
        now = time.monotonic_ns() if now_ns is None else now_ns
        camera_delay_s = body_delay_s if camera_delay_s is None else camera_delay_s
        lens_delay_s = camera_delay_s if lens_delay_s is None else lens_delay_s
        body = self.sample_at(self.capture_time_for(body_delay_s, now))
        if body is None:
            return None
        pose = body
        if camera_delay_s != body_delay_s:
            pose = self.sample_at(self.capture_time_for(camera_delay_s, now)) or body
        lens = pose
        if lens_delay_s != camera_delay_s:
            lens = self.sample_at(self.capture_time_for(lens_delay_s, now)) or pose
        camera = pose.camera
        if camera is not None and lens.camera is not None and lens is not pose:
            camera = camera.with_lens_of(lens.camera)
        return body.with_camera(camera)

    def stats(self, now_ns: int | None = None, performer: int = 0) -> LinkStats:
        """A snapshot of the link (see :class:`.stats.LinkStats`); cheap, thread-safe.
        The point, strain and camera health are ``performer``'s."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        with self._lock:
            sequence = self._sequence
            last = self._counts.last_second(now)
            latency_samples = self._latency.copy()
            points, ages, strain, camera = self._healths.get(performer, Health()).summary(
                now, self.stale_after_s, self.lost_after_s
            )
            newest = self._newest_frame
            rings = list(self._rings.values())
            by_performer = tuple(sorted(self._frames_by_performer.items()))
            newest_arrival = self._newest_arrival_ns
            received = sequence.in_order + sequence.late + sequence.repeated + sequence.too_old
            snapshot = dict(
                time_ns=now,
                address=self.address,
                port=self.port,
                running=self.running,
                receive_buffer_bytes=self.receive_buffer_bytes,
                received=received,
                in_order=sequence.in_order,
                late=sequence.late,
                repeated=sequence.repeated,
                too_old=sequence.too_old,
                lost=sequence.lost,
                malformed=self._malformed,
                restarts=sequence.restarts,
                received_last_s=last[Count.RECEIVED],
                in_order_last_s=last[Count.IN_ORDER],
                late_last_s=last[Count.LATE],
                repeated_last_s=last[Count.REPEATED],
                too_old_last_s=last[Count.TOO_OLD],
                lost_last_s=last[Count.LOST],
                malformed_last_s=last[Count.MALFORMED],
                frames_per_s=float(last[Count.RECEIVED]),
                applied=self._applied,
                applied_per_s=float(last[Count.APPLIED]),
                ring_frames=sum(len(ring) for ring in rings),
                ring_span_s=max((ring.capture_span_ns() for ring in rings), default=0) / 1e9,
                performer_frames=by_performer,
                internal_errors=self._internal_errors + self._receive_errors,
                last_error=self._last_error,
            )
        with self._record_lock:
            writer = self._writer
            snapshot.update(
                recording_path=None if writer is None else str(writer.path),
                recorded_frames=self._recorded,
                recording_errors=self._recording_errors,
            )
        latency = recent_latencies(latency_samples, now)
        return LinkStats(
            **snapshot,
            transit_median_ms=percentile_ms(latency[:, 0], 50),
            transit_p95_ms=percentile_ms(latency[:, 0], 95),
            build_median_ms=percentile_ms(latency[:, 1], 50),
            build_p95_ms=percentile_ms(latency[:, 1], 95),
            newest_sequence=None if newest is None else newest.sequence,
            newest_age_s=None if newest_arrival is None else (now - newest_arrival) / 1e9,
            newest_capture_age_s=None if newest is None else (now - newest.capture_time_ns) / 1e9,
            point_status=points,
            point_ok_age_s=ages,
            strain_status=strain,
            camera_status=camera,
            studio_clock_offset_ms=studio_clock_offset_ms(latency_samples, now),
        )


def _camera_of(bracket, capture_time_ns: int) -> LiveCamera | None:
    if bracket is None:
        return None
    before, after, fraction, _clamped = bracket
    u = float(min(max(fraction, 0.0), 1.0))
    return interpolate_cameras(before.camera, after.camera, u, capture_time_ns)
