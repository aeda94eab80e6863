"""Take files: append-only, crash-safe recordings of the bridge's frames.

Layout (little-endian; full description in ``docs/take-format.md``)::

    file header   8s "LUCYTAKE", u16 format version (1), u16 reserved
    record*       2s sync b"\\xa5L", u8 kind, u32 payload length, payload,
                  u32 CRC-32 of (kind, length, payload)

Kinds: 1 header (UTF-8 JSON: studio config, performer calibrations, ...), 2 frame (one
wire-format datagram, exactly as sent: v2, or v1 in takes recorded before v2), 3 event
(UTF-8 JSON: device connected, lost, ...), 4 header copy (the header's payload again,
right after it: a damaged header must not cost the frames behind it; readers that do not
know kind 4 skip it). Every record is
written with one ``write`` and flushed to the operating system at once, so a ``kill -9``
of the bridge loses at most the record being written; an fsync every second bounds what
a power cut can take. A reader stops at a torn tail (counted in
:attr:`TakeReport.truncated_bytes`) and skips a corrupt record in the middle by hunting
for the next sync that checks (counted in :attr:`TakeReport.corrupt_records`).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import struct
import threading
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from . import wire
from .body import BODY_POINTS
from .files import FileReadError, read_regular_bytes
from .timecode import Timecode

FILE_MAGIC = b"LUCYTAKE"
FORMAT_VERSION = 1
FILE_HEADER = struct.Struct("<8sHH")
SYNC = b"\xa5L"
RECORD_HEAD = struct.Struct("<2sBI")
CRC = struct.Struct("<I")
KIND_HEADER = 1
KIND_FRAME = 2
KIND_EVENT = 3
KIND_HEADER_COPY = 4
MAX_PAYLOAD = 16 * 1024 * 1024  # a header with a large studio config still fits
HEADER_FORMAT = "lucy-live.take"


class TakeError(ValueError):
    """A file that is not a take, or a take that cannot be used; names file and offset."""


class TakeWriteError(TakeError, OSError):
    """A take the system will not write (a full disk, a file-size limit, an I/O error):
    a :class:`TakeError` naming the take and the reason, and an ``OSError`` as the
    failed write itself was, for callers that catch that (with its ``errno``, and the
    take as ``filename``)."""

    def __str__(self) -> str:  # the message, not OSError's "[Errno N] strerror: file"
        return str(self.args[0]) if self.args else ""


SLATE_FORM = "letters, digits, '-', '_' or '.', not starting with '.' (at most 64)"
_SLATE = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,63}")


def check_slate(slate: str) -> str:
    """``slate`` if it is a usable take name (:data:`SLATE_FORM`), else a TakeError."""
    if not isinstance(slate, str) or not _SLATE.fullmatch(slate):
        raise TakeError(f"slate {slate!r} is not a take name: expected {SLATE_FORM}")
    return slate


def take_file_name(slate: str, timecode: Timecode) -> str:
    """``SLATE_HH-MM-SS-FF.take``: a take named by its slate and timecode, never by the
    wall clock. ``:`` and drop-frame's ``;`` are not safe in file names (Windows, shells):
    both become ``-`` (the rate, drop-frame or not, is in the take's header)."""
    label = str(timecode).replace(":", "-").replace(";", "-")
    return f"{check_slate(slate)}_{label}.take"


def new_take_path(folder: str | Path, slate: str, timecode: Timecode) -> Path:
    """A take file in ``folder`` named :func:`take_file_name` that does not exist yet;
    a second take in the same frame gets ``_2`` before ``.take``, then ``_3``..."""
    folder = Path(folder)
    name = take_file_name(slate, timecode)
    path = folder / name
    index = 1
    while os.path.lexists(path):
        index += 1
        path = folder / f"{name.removesuffix('.take')}_{index}.take"
    return path


def encode_record(kind: int, payload: bytes) -> bytes:
    """One record of a take as written: the sync bytes, ``kind``, the payload's length,
    the payload and a CRC-32 of all but the sync (see :data:`RECORD_HEAD`)."""
    if len(payload) > MAX_PAYLOAD:
        raise TakeError(f"record of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    head = RECORD_HEAD.pack(SYNC, kind, len(payload))
    return head + payload + CRC.pack(zlib.crc32(head[2:] + payload))


class TakeWriter:
    """Writes a take as it is recorded. ``header`` is a JSON-compatible dict (the studio
    config and the performers' calibration); it is written, and flushed, before any frame.

    A write the system refuses (a full disk, a file-size limit, an I/O error) raises a
    :class:`TakeWriteError` (a ``TakeError`` and an ``OSError``) naming the take, the
    reason and the frames it holds, and the take
    stops there: that error is kept in :attr:`failed`, every later append raises it at
    once without touching the file, and what was written stays a take (at most its last
    record torn, which the reader counts as truncated). :meth:`close` never raises.
    """

    def __init__(self, path: str | Path, header: dict, *, fsync_interval_s: float = 1.0):
        self.path = Path(path)
        self.fsync_interval_s = fsync_interval_s
        full_header = {"format": HEADER_FORMAT, "version": FORMAT_VERSION, **header}
        full_header.setdefault("created_utc", time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
        payload = json.dumps(full_header, sort_keys=True).encode("utf-8")
        self._lock = threading.Lock()
        # Exclusive create: a take is never silently overwritten (and of two recorders
        # racing for one path, the loser is told so).
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o644)
        except FileExistsError:
            raise TakeError(
                f"{self.path}: already exists (another recorder?); a take is never overwritten"
            ) from None
        except OSError as error:
            raise TakeError(f"{self.path}: cannot create the take: {error.strerror}") from None
        self._size = 0  # bytes of whole records on disk: a failed write is cut back to it
        self.frames = 0
        self.failed: TakeWriteError | None = None
        try:
            self._write(
                FILE_HEADER.pack(FILE_MAGIC, FORMAT_VERSION, 0)
                + encode_record(KIND_HEADER, payload)
                + encode_record(KIND_HEADER_COPY, payload)
            )
            self._sync()
        except TakeError:
            # Not even the header: no take to keep (the file is this writer's own).
            self.close()
            with contextlib.suppress(OSError):
                os.unlink(self.path)
            raise TakeWriteError(
                f"{self.path}: cannot write the take's header: {self._reason}; nothing recorded"
            ) from None
        self._last_sync = time.monotonic()

    def _write(self, data: bytes) -> None:
        """Append ``data`` (whole records) or nothing: a write the disk refuses part-way
        (full, a file-size limit, an I/O error) is cut back to the last whole record, so
        the take stays readable to its last frame, and raises the ``OSError`` naming the
        take. os.write on an O_APPEND descriptor: no user-space buffer to lose on kill -9.
        The lock keeps records whole when device threads log events beside frames."""
        with self._lock:
            if self.failed is not None:
                raise self.failed
            view = memoryview(data)
            try:
                while view:
                    written = os.write(self._fd, view)
                    view = view[written:]
            except OSError as error:
                with contextlib.suppress(OSError):
                    os.ftruncate(self._fd, self._size)
                self._fail(error)
            self._size += len(data)

    def _sync(self) -> None:
        try:
            os.fsync(self._fd)
        except OSError as error:
            self._fail(error)

    def _fail(self, error: OSError) -> None:
        self._reason = error.strerror or str(error)
        self.failed = TakeWriteError(
            f"{self.path}: cannot write the take: {self._reason} (it holds "
            f"{self.frames} frames; recording stopped there)"
        )
        # As the failed write's OSError: which error, and which file.
        self.failed.errno, self.failed.strerror = error.errno, self._reason
        self.failed.filename = str(self.path)
        raise self.failed from None

    def append_frame(self, datagram: bytes) -> None:
        """Append one wire-format datagram (as published)."""
        self._write(encode_record(KIND_FRAME, datagram))
        self.frames += 1
        self._maybe_sync()

    def append_event(self, event: dict) -> None:
        """Append a JSON event (device lost/reconnected, operator marker...)."""
        self._write(encode_record(KIND_EVENT, json.dumps(event, sort_keys=True).encode("utf-8")))
        self._maybe_sync()

    def _maybe_sync(self) -> None:
        now = time.monotonic()
        if now - self._last_sync >= self.fsync_interval_s:
            self._last_sync = now
            self._sync()

    @property
    def size_bytes(self) -> int:
        """Bytes of whole records written (the file's size)."""
        return self._size

    def close(self) -> None:
        """Flush and close; a failure here is kept in :attr:`failed`, never raised."""
        if self._fd >= 0:
            if self.failed is None:
                with contextlib.suppress(TakeError):
                    self._sync()
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> TakeWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class TakeReport:
    """What reading a take found besides its frames."""

    frames: int = 0
    events: int = 0
    corrupt_records: int = 0  # records in the middle that failed their CRC, skipped
    bad_frames: int = 0  # records whose CRC held but whose datagram did not decode
    truncated_bytes: int = 0  # a torn record at the end (the recorder was killed)
    skipped_bytes: int = 0
    header_damage: str = ""  # empty when the file header and the header record were intact


@dataclass
class Take:
    header: dict
    frames: list[wire.Frame]
    datagrams: list[bytes]
    events: list[dict]
    report: TakeReport = field(default_factory=TakeReport)


def iter_records(path: str | Path, report: TakeReport) -> Iterator[tuple[int, int, bytes]]:
    """(offset, kind, payload) of every record that checks, in file order."""
    path = Path(path)
    data = _read(path)
    if len(data) < FILE_HEADER.size:
        raise TakeError(f"{path}: {len(data)} bytes is too short for a take file header")
    magic, version, reserved = FILE_HEADER.unpack_from(data, 0)
    if magic != FILE_MAGIC or version != FORMAT_VERSION:
        # A damaged file header in front of a header record (or its copy) that checks is
        # a take all the same, also when the header record itself is damaged too; anything
        # else is not a take (or a later format) and is refused.
        if _first_header_record(data) is None:
            if magic != FILE_MAGIC:
                raise TakeError(f"{path}: bytes 0-7 are {magic!r}; expected {FILE_MAGIC!r}")
            raise TakeError(f"{path}: take format version {version}; this reader reads 1")
        report.header_damage = (
            f"file header damaged (bytes 0-11 are {data[: FILE_HEADER.size].hex()}); "
            "its records check and were read"
        )
    elif reserved != 0:
        report.header_damage = (
            f"file header damaged: bytes 10-11 (reserved) are {data[10:12].hex()}; "
            "expected 0000 (the records check and were read)"
        )
    offset = FILE_HEADER.size
    end = len(data)
    view = memoryview(data)  # the CRC reads slices of it without copying them
    while offset < end:
        complete = _check_record(data, offset, view)
        if complete is not None:
            kind, payload, next_offset = complete
            yield offset, kind, payload
            offset = next_offset
            continue
        # Torn or corrupt: find the next record that checks; none means a torn tail.
        hunt = data.find(SYNC, offset + 1)
        while hunt >= 0 and _check_record(data, hunt) is None:
            hunt = data.find(SYNC, hunt + 1)
        if hunt < 0:
            report.truncated_bytes += end - offset
            return
        report.corrupt_records += 1
        report.skipped_bytes += hunt - offset
        offset = hunt


MAX_TAKE_BYTES = 4 << 30  # a take file is read whole: at most 4 GiB (~15 h of 2 performers)
HEADER_HUNT_BYTES = MAX_PAYLOAD + RECORD_HEAD.size + CRC.size
"""How far past the file header a damaged take's header record (or its copy) is looked
for: the copy follows the header record, which is at most one record long."""


def _first_header_record(data: bytes) -> int | None:
    """The offset of the first record that checks, when it is a header or header copy
    and lies within :data:`HEADER_HUNT_BYTES` of the file header's end; else None."""
    hunt = data.find(SYNC, FILE_HEADER.size, FILE_HEADER.size + 2 * HEADER_HUNT_BYTES)
    while hunt >= 0:
        record = _check_record(data, hunt)
        if record is not None:
            return hunt if record[0] in (KIND_HEADER, KIND_HEADER_COPY) else None
        hunt = data.find(SYNC, hunt + 1, FILE_HEADER.size + 2 * HEADER_HUNT_BYTES)
    return None


def _read(path: Path) -> bytes:
    """The take's bytes as they were when it was opened: a regular file of at most
    :data:`MAX_TAKE_BYTES` (``common/files.py``: a FIFO, a device or a socket is refused,
    never read; a FIFO would block, ``/dev/zero`` never ends)."""
    try:
        return read_regular_bytes(path, "take file", MAX_TAKE_BYTES)
    except FileReadError as error:
        raise TakeError(str(error)) from None


def _check_record(
    data: bytes, offset: int, view: memoryview | None = None
) -> tuple[int, bytes, int] | None:
    """(kind, payload, next offset) of the record at ``offset`` if it checks, else None;
    ``view`` (a memoryview of ``data``) lets the CRC read without copying the record."""
    if offset + RECORD_HEAD.size + CRC.size > len(data):
        return None
    sync, kind, length = RECORD_HEAD.unpack_from(data, offset)
    if sync != SYNC or length > MAX_PAYLOAD:
        return None
    payload_start = offset + RECORD_HEAD.size
    payload_end = payload_start + length
    if payload_end + CRC.size > len(data):
        return None
    (crc,) = CRC.unpack_from(data, payload_end)
    if crc != zlib.crc32((data if view is None else view)[offset + 2 : payload_end]):
        return None
    return kind, data[payload_start:payload_end], payload_end + CRC.size


def load(path: str | Path, *, decode_frames: bool = True) -> Take:
    """Every complete frame of a take, its header and events (see the module docstring).

    With ``decode_frames=False`` only the checked datagrams are returned (``frames`` stays
    empty), for a caller that decodes them all at once with :func:`wire.decode_batch`.
    """
    report = TakeReport()
    header: dict | None = None
    frames: list[wire.Frame] = []
    datagrams: list[bytes] = []
    events: list[dict] = []
    header_kind = None
    for offset, kind, payload in iter_records(path, report):
        if kind in (KIND_HEADER, KIND_HEADER_COPY) and header is None:
            header_kind = kind
            try:
                header = json.loads(payload.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as error:
                raise TakeError(
                    f"{path}: header record at byte {offset} is not JSON: {error}"
                ) from None
            except RecursionError:
                raise TakeError(
                    f"{path}: header record at byte {offset} is nested too deep (past the "
                    "JSON reader's depth limit); expected a JSON object"
                ) from None
            if not isinstance(header, dict):
                raise TakeError(
                    f"{path}: header record at byte {offset} is a JSON "
                    f"{type(header).__name__}; expected an object"
                )
            if header.get("format") != HEADER_FORMAT:
                raise TakeError(
                    f"{path}: header 'format' is {header.get('format')!r}; "
                    f"expected {HEADER_FORMAT!r}"
                )
        elif kind == KIND_FRAME:
            if not decode_frames:
                datagrams.append(payload)
                continue
            try:
                frames.append(wire.decode(payload))
                datagrams.append(payload)
            except wire.WireError:
                report.bad_frames += 1
        elif kind == KIND_EVENT:
            try:
                events.append(json.loads(payload.decode("utf-8")))
            except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
                report.bad_frames += 1
    if header is None:
        if not datagrams and not frames:
            raise TakeError(f"{path}: no header record (the take was cut before it started)")
        # Header and copy both lost (or a take from before the copy): the frames carry
        # everything but the studio, the performers and the lens. Recover, and say so.
        header = {
            "format": HEADER_FORMAT,
            "version": FORMAT_VERSION,
            "point_names": list(BODY_POINTS),
            # What the frames say (byte 4), not this reader's: a take from before v2.
            "wire_version": datagrams[0][4] if len(datagrams[0]) > 4 else wire.VERSION,
            "performers": {},
            "recovered": True,
        }
        report.header_damage = _join(
            report.header_damage,
            "header record lost: the frames were read without it (no studio, performers or "
            "lens; give the bake --profile)",
        )
    elif header_kind == KIND_HEADER_COPY:
        report.header_damage = _join(
            report.header_damage, "header record damaged: its copy was used"
        )
    _fill_timecode_start(header, events)
    _fill_cast_profiles(header, events)
    report.frames = len(frames) if decode_frames else len(datagrams)
    report.events = len(events)
    return Take(header, frames, datagrams, events, report)


def _fill_timecode_start(header: dict, events: list[dict]) -> None:
    """The header is written before the first frame; the bridge records the first
    frame's timecode in a ``"timecode"`` event, which fills ``header["timecode"]["start"]``
    (a take without one keeps ``null``; a take from before timecode has no such table)."""
    table = header.get("timecode")
    if not isinstance(table, dict) or table.get("start") is not None:
        return
    for event in events:
        if isinstance(event, dict) and event.get("event") == "timecode":
            table["start"] = event.get("start")
            return


PROFILE_EVENT = "profile"
"""A ``{"event": "profile", "performer": ID, "profile": {...}}`` event: a performer's
profile learnt after the header was written (a live recording starts at the first
datagram, before the bridge announces a virtual performer's profile)."""


def _fill_cast_profiles(header: dict, events: list[dict]) -> None:
    """A cast entry whose ``"profile"`` is null takes the first ``"profile"`` event of its
    performer id; an entry with a profile keeps it (what the recording started with)."""
    cast = header.get("cast")
    if not isinstance(cast, list):
        return
    for event in events:
        if not isinstance(event, dict) or event.get("event") != PROFILE_EVENT:
            continue
        profile = event.get("profile")
        for entry in cast:
            same = isinstance(entry, dict) and entry.get("id") == event.get("performer")
            if same and entry.get("profile") is None and isinstance(profile, dict):
                entry["profile"] = profile


def _join(first: str, second: str) -> str:
    return f"{first}; {second}" if first else second


def timecode_summary(frames: list[wire.Frame]) -> dict:
    """``{"timecode_start", "timecode_end", "timecode_rate"}``: the labels of the first and
    last frame (in file order) that has a timecode and the first one's rate spelling
    (``"29.97df"``), each None when no frame has one (every frame of a v1 take)."""
    timed = [frame.timecode for frame in frames if frame.timecode is not None]
    if not timed:
        return {"timecode_start": None, "timecode_end": None, "timecode_rate": None}
    return {
        "timecode_start": str(timed[0]),
        "timecode_end": str(timed[-1]),
        "timecode_rate": str(timed[0].rate),
    }


def frame_to_json(frame: wire.Frame) -> dict:
    """A frame as plain JSON values (for ``lucy-bridge dump --json``)."""
    points = {}
    for index, name in enumerate(BODY_POINTS):
        status = int(frame.status[index])
        if status == wire.STATUS_ABSENT:
            continue
        points[name] = {
            "status": wire.STATUS_NAMES[status],
            "position_m": [round(float(v), 6) for v in frame.positions[index]],
            "orientation_wxyz": [round(float(v), 6) for v in frame.orientations[index]],
            "age_us": int(frame.age_us[index]),
        }
    out: dict = {
        "sequence": frame.sequence,
        "capture_time_ns": frame.capture_time_ns,
        "studio_time_ns": frame.studio_time_ns,
        "timecode": None if frame.timecode is None else str(frame.timecode),
        "performer": frame.performer,
        "points": points,
    }
    if frame.strain_status != wire.STATUS_ABSENT:
        out["strain"] = [round(float(v), 6) for v in frame.strain]
        out["strain_status"] = wire.STATUS_NAMES[frame.strain_status]
    if frame.camera is not None:
        c = frame.camera
        out["camera"] = {
            "id": c.camera_id,
            "status": wire.STATUS_NAMES.get(c.status, str(c.status)),
            "pan_deg": c.pan,
            "tilt_deg": c.tilt,
            "roll_deg": c.roll,
            "position_m": list(c.position),
            "zoom": c.zoom,
            "focus": c.focus,
        }
    return out
