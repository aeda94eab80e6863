"""The control channel: the operator's live session publishes what changes the picture,
and every render node applies it (no bpy here: the listener's thread never touches it).

What changes the picture is one :class:`ControlState`: each bound performer's
correspondence tables (with the rig's edit revision) and profile, the three delays
(frames at the studio's rate), the camera's lens calibration, the retargeting method and
the drive target. The operator's :class:`ControlPublisher` sends the *whole* state as one
UDP datagram each time it changes and repeats it every :data:`REPEAT_S` seconds, so a
node started late needs nothing else and a lost datagram costs nothing. A node's
:class:`ControlListener` keeps the newest valid state; it never keeps one that is
malformed or comes from another source than the configured operator, and counts both.

The datagram (``docs/wire-format.md``, "Control channel")::

    {"format": "lucy-live.control", "version": 1, "session": "<16 hex digits>",
     "seq": n, "revision": r, "state": {...}}

UTF-8 JSON. ``session`` is the publishing session's random id (a new one when the
operator restarts: the revision ordering starts afresh), ``seq`` counts datagrams sent,
``revision`` increases each time the state changes. A document over
:data:`MAX_PLAIN_BYTES` (several performers' profiles and long tables) is sent
zlib-compressed behind the 4 bytes :data:`COMPRESSED_MAGIC`; one that is still too big
for a UDP datagram is refused loudly (:class:`ControlError`) at :meth:`publish`.
"""

from __future__ import annotations

import json
import math
import secrets
import socket
import struct
import threading
import time
import zlib
from dataclasses import dataclass, field
from typing import Final

from ...common import urls
from ..core.delays import DelayError, LiveDelays
from ..core.lens import LensCalibration, LensTableError
from ..core.methods import DriveTarget, RetargetMethod, choices
from ..core.profile import PerformerProfile, ProfileError
from ..core.tables import CorrespondenceTables, TableError

FORMAT: Final = "lucy-live.control"
VERSION: Final = 1
DEFAULT_PORT: Final = 47476  # the bridge's frames are on 47474, its status on 47475
REPEAT_S: Final = 0.5  # the current state is sent again this often (s)
MAX_PLAIN_BYTES: Final = 65_000  # below the IPv4 UDP payload limit of 65,507 bytes
MAX_DATAGRAM_BYTES: Final = 65_507
COMPRESSED_MAGIC: Final = b"LCZ1"  # then zlib of the same JSON document
MAX_INFLATED_BYTES: Final = 8 << 20  # a compressed datagram may not inflate past this
RECEIVE_SIZE: Final = 65_536
MAX_PERFORMER: Final = 254


class ControlError(ValueError):
    """A control message or address that is not what this module expects (names the
    field or the value, and the expected form)."""


# --------------------------------------------------------------------------------------
# The state


@dataclass(frozen=True)
class ControlState:
    """Everything the operator's session holds that changes the picture.

    ``tables``: performer id -> the :meth:`CorrespondenceTables.to_dict` document of the
    tables driving that performer's rig; ``tables_revisions``: performer id -> the rig's
    table edit counter (``Armature.lucy.tables_revision``: 0 never edited) for the node's
    log. ``profiles``: performer id -> :meth:`PerformerProfile.to_dict` (metres,
    quaternions (w, x, y, z)). A performer whose profile or tables the operator does not
    know yet is absent. ``delays``: frames at the studio's rate. ``lens``: the
    :meth:`LensCalibration.to_json` document as a dict. Compare states with ``==``."""

    tables: dict[int, dict] = field(default_factory=dict)
    tables_revisions: dict[int, int] = field(default_factory=dict)
    profiles: dict[int, dict] = field(default_factory=dict)
    delays: LiveDelays = field(default_factory=LiveDelays)
    lens: dict = field(default_factory=lambda: json.loads(LensCalibration().to_json()))
    method: RetargetMethod = RetargetMethod.TABLES
    target: DriveTarget = DriveTarget.AUTO

    __hash__ = None  # dicts inside: equal states compare equal, none is hashed

    def __post_init__(self) -> None:
        # Every performer's tables have a revision (0: never edited), as decoded.
        if set(self.tables_revisions) != set(self.tables):
            revisions = {p: self.tables_revisions.get(p, 0) for p in self.tables}
            object.__setattr__(self, "tables_revisions", revisions)

    def profile_of(self, performer: int) -> PerformerProfile | None:
        data = self.profiles.get(performer)
        return None if data is None else PerformerProfile.from_dict(data)

    def tables_of(self, performer: int) -> CorrespondenceTables | None:
        data = self.tables.get(performer)
        return None if data is None else CorrespondenceTables.from_dict(data)

    def lens_calibration(self) -> LensCalibration:
        return LensCalibration.from_json(self.lens)

    def to_dict(self) -> dict:
        """The message's ``"state"`` object (JSON-compatible; performer ids as strings)."""
        performers = sorted(set(self.tables) | set(self.profiles))
        return {
            "tables": {
                str(p): {"revision": self.tables_revisions.get(p, 0), "tables": self.tables[p]}
                for p in performers
                if p in self.tables
            },
            "profiles": {str(p): self.profiles[p] for p in performers if p in self.profiles},
            "delays": self.delays.to_dict(),
            "lens": self.lens,
            "method": self.method.value,
            "target": self.target.value,
        }

    @classmethod
    def from_dict(cls, data) -> ControlState:
        """Parse and validate the ``"state"`` object; :class:`ControlError` names the field
        (``state.tables.0: table 'hand.L.x' row 2 ...``). Every table, profile and the lens
        are parsed by their own classes, whose messages are kept."""
        if not isinstance(data, dict):
            raise ControlError(f"state: expected an object, got {type(data).__name__}")
        keys = ("tables", "profiles", "delays", "lens", "method", "target")
        missing = [k for k in keys if k not in data]
        if missing:
            raise ControlError(f"state.{missing[0]}: missing")
        tables, revisions = _parse_tables(data["tables"])
        profiles = _by_performer(data["profiles"], "state.profiles")
        for performer, profile in profiles.items():
            _checked(PerformerProfile.from_dict, profile, f"state.profiles.{performer}")
        try:
            delays = LiveDelays.from_dict(data["delays"])
        except DelayError as error:
            raise ControlError(f"state.{error}") from None
        lens = data["lens"]
        if not isinstance(lens, dict):
            raise ControlError(f"state.lens: expected an object, got {type(lens).__name__}")
        _checked(LensCalibration.from_json, lens, "state.lens")
        return cls(
            tables=tables,
            tables_revisions=revisions,
            profiles=profiles,
            delays=delays,
            lens=lens,
            method=_member(RetargetMethod, data["method"], "state.method"),
            target=_member(DriveTarget, data["target"], "state.target"),
        )


def _checked(parse, data, where: str) -> None:
    try:
        parse(data)
    except (TableError, ProfileError, LensTableError) as error:
        raise ControlError(f"{where}: {error}") from None
    except (TypeError, ValueError, AttributeError) as error:  # a value of the wrong shape
        raise ControlError(f"{where}: {type(error).__name__}: {error}") from None


def _member(kind, value, where: str):
    try:
        return kind(value)
    except ValueError:
        raise ControlError(f"{where}: expected {choices(kind)}, got {value!r}") from None


def _by_performer(data, where: str) -> dict[int, dict]:
    """An object keyed by performer id ("0" .. "254") of objects, as {int: dict}."""
    if not isinstance(data, dict):
        raise ControlError(f"{where}: expected an object keyed by performer id")
    out = {}
    for key, value in data.items():
        if not (isinstance(key, str) and key.isdigit() and int(key) <= MAX_PERFORMER):
            raise ControlError(f"{where}: key {key!r} is not a performer id 0..{MAX_PERFORMER}")
        if not isinstance(value, dict):
            raise ControlError(f"{where}.{key}: expected an object, got {type(value).__name__}")
        out[int(key)] = value
    return out


def _parse_tables(data) -> tuple[dict[int, dict], dict[int, int]]:
    tables, revisions = {}, {}
    for performer, entry in _by_performer(data, "state.tables").items():
        where = f"state.tables.{performer}"
        revision = entry.get("revision")
        if not _is_count(revision):
            raise ControlError(f"{where}.revision: expected an integer 0 or more, got {revision!r}")
        _checked(CorrespondenceTables.from_dict, entry.get("tables"), f"{where}.tables")
        tables[performer] = entry["tables"]
        revisions[performer] = revision
    return tables, revisions


def _is_count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


# --------------------------------------------------------------------------------------
# The message


@dataclass(frozen=True)
class ControlMessage:
    """One decoded control datagram: the publishing session's id, the datagram's count
    (``seq``), the state's ``revision`` and the state."""

    session: str
    seq: int
    revision: int
    state: ControlState


def encode_message(session: str, seq: int, revision: int, state_json: str) -> bytes:
    """The datagram for ``state_json`` (``json.dumps(state.to_dict())``): plain UTF-8 JSON
    up to :data:`MAX_PLAIN_BYTES`, else :data:`COMPRESSED_MAGIC` + zlib. Raises
    :class:`ControlError` (naming the size) when even that is over a UDP datagram."""
    head = json.dumps({"format": FORMAT, "version": VERSION, "session": session})
    text = f'{head[:-1]}, "seq": {seq}, "revision": {revision}, "state": {state_json}}}'
    data = text.encode("utf-8")
    if len(data) <= MAX_PLAIN_BYTES:
        return data
    packed = COMPRESSED_MAGIC + zlib.compress(data, 6)
    if len(packed) > MAX_DATAGRAM_BYTES:
        raise ControlError(
            f"control state of {len(data)} bytes ({len(packed)} compressed) does not fit a "
            f"UDP datagram of {MAX_DATAGRAM_BYTES} bytes: fewer performers or table rows"
        )
    return packed


def _inflate(data: bytes) -> bytes:
    inflater = zlib.decompressobj()
    try:
        text = inflater.decompress(data[len(COMPRESSED_MAGIC) :], MAX_INFLATED_BYTES)
    except zlib.error as error:
        raise ControlError(f"compressed control datagram: not zlib ({error})") from None
    if inflater.unconsumed_tail or not inflater.eof:
        raise ControlError(
            f"compressed control datagram: truncated, or inflates past {MAX_INFLATED_BYTES} bytes"
        )
    return text


def decode_envelope(data: bytes) -> tuple[str, int, int, object]:
    """The datagram's (session, seq, revision, raw ``"state"``), the envelope checked and
    the state not yet (:meth:`ControlState.from_dict` does that); :class:`ControlError`
    names the field. Cheap (one ``json.loads``): a listener parses the state only for a
    new revision, and holds a repeat's raw state equal to the one it parsed."""
    if data.startswith(COMPRESSED_MAGIC):
        data = _inflate(data)
    try:
        document = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ControlError(f"not a UTF-8 JSON control message ({error})") from None
    except RecursionError:
        raise ControlError("not a control message: JSON nested too deep") from None
    if not isinstance(document, dict):
        raise ControlError(f"control message: expected an object, got {type(document).__name__}")
    if document.get("format") != FORMAT:
        raise ControlError(f"format: expected {FORMAT!r}, got {document.get('format')!r}")
    if document.get("version") != VERSION or isinstance(document.get("version"), bool):
        raise ControlError(f"version: expected {VERSION}, got {document.get('version')!r}")
    session = document.get("session")
    if not isinstance(session, str) or not 0 < len(session) <= 64:
        raise ControlError(f"session: expected an id of 1 to 64 characters, got {session!r}")
    for key in ("seq", "revision"):
        if not _is_count(document.get(key)):
            raise ControlError(f"{key}: expected an integer 0 or more, got {document.get(key)!r}")
    if "state" not in document:
        raise ControlError("state: missing")
    return session, document["seq"], document["revision"], document["state"]


def decode_message(data: bytes) -> ControlMessage:
    """Parse and validate one datagram, its state too; :class:`ControlError` names the
    field."""
    session, seq, revision, state = decode_envelope(data)
    return ControlMessage(session, seq, revision, ControlState.from_dict(state))


def state_json(state: ControlState) -> str:
    """The state as the message carries it (compact; no NaN: a profile has none)."""
    return json.dumps(state.to_dict(), separators=(",", ":"), allow_nan=False)


# --------------------------------------------------------------------------------------
# Addresses


def parse_source(text: str) -> tuple[str, int | None]:
    """``HOST`` or ``HOST:PORT`` (the configured operator) as (IPv4 address, port or
    None); a host name is resolved once, here. :class:`ControlError` names the text."""
    form = "HOST or HOST:PORT of the operator's machine, e.g. 192.168.1.20 or 10.0.0.5:47500"
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host, port_text = text, ""
    port = None
    if port_text:
        if not port_text.isdigit() or not 0 < int(port_text) < 65536:
            raise ControlError(
                f"control source {text!r}: port {port_text!r} is not 1..65535 ({form})"
            )
        port = int(port_text)
    if not host:
        raise ControlError(f"control source {text!r}: no host ({form})")
    try:
        address = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
    except (socket.gaierror, UnicodeError) as error:
        raise ControlError(
            f"control source {text!r}: cannot resolve {host!r} ({error}; {form})"
        ) from None
    return address, port


# --------------------------------------------------------------------------------------
# The operator's side


@dataclass(frozen=True)
class PublisherStats:
    """The publisher's counts: datagrams sent, the state's revision, send errors (the
    last one's text), the last datagram's size in bytes and whether it was compressed."""

    sent: int
    revision: int
    send_errors: int
    last_error: str
    datagram_bytes: int
    compressed: bool


class ControlPublisher:
    """Sends the operator's :class:`ControlState` to ``address:port`` (loopback, a host,
    or a multicast group with ``multicast_ttl``) from ``source_address:source_port``
    (default any: the port a node's ``source=HOST:PORT`` names must be fixed here).

    :meth:`publish` is what the operator's tick calls each frame: it sends at once when
    the state changed (a new revision) and otherwise only every ``repeat_s`` seconds, so
    its cost on a tick is one comparison (equal dicts of identical objects compare by
    identity). A send that fails (no route) is counted, never raised: the operator's
    session must not stop because the network did."""

    def __init__(
        self,
        address: str,
        port: int = DEFAULT_PORT,
        multicast_ttl: int = 1,
        *,
        source_address: str = "",
        source_port: int = 0,
        repeat_s: float = REPEAT_S,
        session: str | None = None,
    ) -> None:
        self.destination = (address, port)
        self.repeat_s = repeat_s
        self.session = session or secrets.token_hex(8)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if urls.is_multicast(address):
                self.socket.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, multicast_ttl)
                self.socket.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            self.socket.bind((source_address, source_port))
        except OSError as error:
            self.socket.close()
            raise ControlError(
                f"control publisher: cannot send from {source_address or '*'}:{source_port} "
                f"to {address}:{port}: {error.strerror or error}"
            ) from None
        self._state: ControlState | None = None
        self._state_json = ""
        self._revision = 0
        self._seq = 0
        self._last_sent = -math.inf
        self._send_errors = 0
        self._last_error = ""
        self._datagram_bytes = 0
        self._compressed = False

    @property
    def revision(self) -> int:
        return self._revision

    @property
    def source(self) -> tuple[str, int]:
        """(address, port) the datagrams leave from."""
        return self.socket.getsockname()

    def publish(self, state: ControlState, now: float | None = None) -> bool:
        """Make ``state`` the current one; send it now if it changed, else repeat the
        current one when ``repeat_s`` has passed. ``now``: ``time.monotonic()`` s.
        Returns whether a datagram was sent. Raises :class:`ControlError` when the state
        does not fit a datagram (it is then not made current)."""
        if state != self._state:
            text = state_json(state)
            datagram = encode_message(self.session, self._seq, self._revision + 1, text)
            self._state, self._state_json = state, text
            self._revision += 1
            return self._send(time.monotonic() if now is None else now, datagram)
        return self.poll(now)

    def poll(self, now: float | None = None) -> bool:
        """Repeat the current state if ``repeat_s`` has passed since the last send."""
        now = time.monotonic() if now is None else now
        if self._state is None or now - self._last_sent < self.repeat_s:
            return False
        return self._send(now)

    def _send(self, now: float, datagram: bytes | None = None) -> bool:
        if datagram is None:
            datagram = encode_message(self.session, self._seq, self._revision, self._state_json)
        self._last_sent = now
        self._seq += 1
        self._datagram_bytes = len(datagram)
        self._compressed = datagram.startswith(COMPRESSED_MAGIC)
        try:
            self.socket.sendto(datagram, self.destination)
        except OSError as error:  # nobody listening on loopback, no route: counted
            self._send_errors += 1
            self._last_error = f"{self.destination[0]}:{self.destination[1]}: {error}"
            return False
        return True

    def stats(self) -> PublisherStats:
        return PublisherStats(
            sent=self._seq - self._send_errors,
            revision=self._revision,
            send_errors=self._send_errors,
            last_error=self._last_error,
            datagram_bytes=self._datagram_bytes,
            compressed=self._compressed,
        )

    def close(self) -> None:
        self.socket.close()


# --------------------------------------------------------------------------------------
# The render node's side


@dataclass(frozen=True)
class ListenerStats:
    """What a node shows about its control channel.

    ``received``: datagrams in; ``applied``: new revisions kept as the latest state;
    ``repeated``: valid repeats of the current revision; ``malformed``: refused (not
    JSON, wrong format or version, a field of the wrong type, a revision going back
    within one session), ``last_reason`` the last one's reason (naming the field);
    ``foreign``: from another source than the configured one, never looked at further
    (``last_foreign`` its address); ``sessions``: publishing sessions seen (a restarted
    operator is a new one); ``seconds_since_last``: since the last valid datagram
    (None before one); ``session``, ``revision``: of the latest state."""

    received: int = 0
    applied: int = 0
    repeated: int = 0
    malformed: int = 0
    foreign: int = 0
    last_reason: str = ""
    last_foreign: str = ""
    sessions: int = 0
    seconds_since_last: float | None = None
    session: str = ""
    revision: int | None = None

    def describe(self) -> str:
        """One line for a node's log or panel."""
        if self.revision is None:
            line = "control: no state yet"
        else:
            ago = self.seconds_since_last or 0.0
            line = f"control: revision {self.revision} of session {self.session} ({ago:.1f} s ago)"
        if self.malformed:
            line += f"; {self.malformed} malformed (last: {self.last_reason})"
        if self.foreign:
            line += f"; {self.foreign} from a foreign source (last: {self.last_foreign})"
        return line


class ControlListener:
    """Receives control datagrams on ``address:port`` (``""``: every interface), or on a
    multicast group it joins, in a daemon thread that never touches bpy, and keeps the
    newest valid state (:meth:`latest`).

    ``source`` (``"HOST"`` or ``"HOST:PORT"``, the configured operator): a datagram from
    any other address (or port, when given) is counted ``foreign`` and never parsed.
    None accepts any sender (a studio of one operator on a private network).

    Ordering: within one publishing ``session`` a revision lower than the latest is
    refused as malformed; a new session id (the operator restarted) starts afresh."""

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        address: str = "",
        multicast_group: str | None = None,
        source: str | None = None,
        *,
        interface: str = "0.0.0.0",
    ) -> None:
        if multicast_group is not None and not urls.is_multicast(multicast_group):
            raise ControlError(f"multicast_group {multicast_group!r} is not a multicast address")
        self.requested_port = port
        self.port = port
        self.address = address
        self.multicast_group = multicast_group
        self.interface = interface
        self.source = source
        self._source = parse_source(source) if source is not None else None
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._socket: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stats = ListenerStats()
        self._latest: ControlMessage | None = None
        self._latest_raw: object = None  # its "state" as received, to hold repeats to
        self._last_valid: float | None = None

    def start(self) -> ControlListener:
        """Bind and start the thread; :class:`ControlError` names a port it cannot bind."""
        if self._thread is not None:
            raise ControlError("this ControlListener was already started; make a new one")
        self._socket = self._open_socket()
        self.port = self._socket.getsockname()[1]
        self._thread = threading.Thread(
            target=self._run, name=f"lucy-live-control-{self.port}", daemon=True
        )
        self._thread.start()
        return self

    def _open_socket(self) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        where = f"{self.multicast_group or self.address or '*'}:{self.requested_port}"
        try:
            if self.multicast_group is not None:
                # Several nodes on one machine share the group's port.
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                sock.bind((self.multicast_group, self.requested_port))
                membership = struct.pack(
                    "4s4s",
                    socket.inet_aton(self.multicast_group),
                    socket.inet_aton(self.interface),
                )
                sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
            else:
                sock.bind((self.address, self.requested_port))
            sock.settimeout(0.1)
        except OSError as error:
            sock.close()
            raise ControlError(
                f"control listener: cannot listen on {where}: {error.strerror or error}"
            ) from None
        return sock

    def _run(self) -> None:
        sock = self._socket
        while not self._stopping.is_set():
            try:
                data, sender = sock.recvfrom(RECEIVE_SIZE)
            except TimeoutError:
                continue
            except OSError:
                if self._stopping.is_set():
                    return
                continue
            try:
                self._take(data, sender)
            except Exception as error:  # the thread outlives any datagram
                self._count_malformed(f"unreadable datagram ({type(error).__name__}: {error})")

    def _from_source(self, sender: tuple[str, int]) -> bool:
        if self._source is None:
            return True
        host, port = self._source
        return sender[0] == host and (port is None or sender[1] == port)

    def _take(self, data: bytes, sender: tuple[str, int]) -> None:
        """Count and judge one datagram (the thread's; a test may call it directly)."""
        now = time.monotonic()
        stats = self._stats
        if not self._from_source(sender):
            with self._lock:
                self._stats = _replace(
                    stats,
                    received=stats.received + 1,
                    foreign=stats.foreign + 1,
                    last_foreign=f"{sender[0]}:{sender[1]}",
                )
            return
        try:
            message, raw = self._judge(data)
        except ControlError as error:
            self._count_malformed(str(error))
            return
        latest = self._latest
        new = message is not None
        same_session = latest is not None and (message or latest).session == latest.session
        with self._lock:
            self._last_valid = now
            if new:
                self._latest, self._latest_raw = message, raw
            self._stats = _replace(
                stats,
                received=stats.received + 1,
                applied=stats.applied + new,
                repeated=stats.repeated + (not new),
                sessions=stats.sessions + (not same_session),
                session=self._latest.session,
                revision=self._latest.revision,
            )

    def _count_malformed(self, reason: str) -> None:
        with self._lock:
            stats = self._stats
            self._stats = _replace(
                stats,
                received=stats.received + 1,
                malformed=stats.malformed + 1,
                last_reason=reason,
            )

    def _judge(self, data: bytes) -> tuple[ControlMessage | None, object]:
        """(the message, its raw state) for a new revision; (None, raw) for a repeat of
        the latest; :class:`ControlError` for a malformed one or a revision gone back."""
        session, seq, revision, raw = decode_envelope(data)
        latest = self._latest
        if latest is not None and latest.session == session:
            if revision < latest.revision:
                raise ControlError(
                    f"revision: {revision} after {latest.revision} within session {session} "
                    "(a revision never goes back)"
                )
            if revision == latest.revision:
                if raw != self._latest_raw:
                    raise ControlError(
                        f"state: differs from revision {revision}'s without a new revision"
                    )
                return None, raw
        return ControlMessage(session, seq, revision, ControlState.from_dict(raw)), raw

    def latest(self) -> ControlState | None:
        """The newest valid state (the same object until a new revision arrives)."""
        with self._lock:
            return None if self._latest is None else self._latest.state

    def latest_message(self) -> ControlMessage | None:
        with self._lock:
            return self._latest

    def stats(self) -> ListenerStats:
        with self._lock:
            stats, last = self._stats, self._last_valid
        since = None if last is None else time.monotonic() - last
        return _replace(stats, seconds_since_last=since)

    def close(self) -> None:
        """Stop the thread and close the socket (idempotent)."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._socket is not None:
            self._socket.close()

    def __enter__(self) -> ControlListener:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()


def _replace(stats: ListenerStats, **changes) -> ListenerStats:
    values = {**vars(stats), **changes}
    return ListenerStats(**values)
