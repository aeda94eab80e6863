"""The bridge's status datagrams (frame port + 1, ``docs/wire-format.md``), received.

The bridge sends twice a second a JSON object describing its devices and, for virtual
performers, their profiles. :class:`BridgeStatusListener` keeps the newest valid one on
a daemon thread (never touching bpy); anything else that arrives is counted as
malformed and dropped, and a status from any host but the configured source (the host
the frames come from) is counted as refused and never used. A profile in a status is
held to the performer limits every profile is (:func:`..common.plausibility
.profile_size_problem`: ``lucy calibrate``'s stature range and the segment shares); one
outside them is left out of the cast (:meth:`BridgeStatusListener.implausible_profiles`
counts them). Pure Python: no bpy.
"""

from __future__ import annotations

import ipaddress
import json
import socket
import struct
import threading
import time
from collections.abc import Callable

from ...common.plausibility import profile_size_problem
from ...common.timecode import FrameGrid, Timecode, TimecodeError

STATUS_FORMAT = "lucy-live.bridge-status"
MAX_STATUS_BYTES = 65535


class BridgeStatusListener:
    """Newest bridge status on ``address``:``port`` (the frame port + 1 by convention).

    ``latest()`` returns (dict, arrival monotonic seconds) or None; ``malformed`` counts
    datagrams that were not a status object. ``start()``/``stop()`` as the receiver's.

    ``source``: the host a status is accepted from, or a callable giving it (e.g. the
    live receiver's :attr:`~.receiver.LiveReceiver.sender`, the host the frames come
    from; None while no frame has arrived), or None: any host (a listener on its own, as
    ``lucy nodes`` has none). While a callable's host is not known yet, the newest status
    is held and used once its host turns out to be the source's; a status from another
    host is counted in ``refused`` and never used."""

    def __init__(
        self,
        port: int,
        address: str = "127.0.0.1",
        source: str | Callable[[], str | None] | None = None,
    ) -> None:
        self.address = address
        self.port = port
        self.source = source
        self.malformed = 0
        self.received = 0
        self.refused = 0
        self._lock = threading.Lock()
        self._latest: tuple[dict, float] | None = None
        self._pending: tuple[str, dict, float] | None = None  # (host, status, arrival)
        self._grid_cache: tuple[object, FrameGrid | None] = (None, None)
        self._socket: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()

    def start(self) -> BridgeStatusListener:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if ipaddress.ip_address(self.address).is_multicast:
                # Every machine (and every Blender on one machine) on the studio's group
                # hears the bridge's status, as its frames: share the port, join the group.
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                try:
                    sock.bind((self.address, self.port))
                except OSError:  # Windows cannot bind a group address
                    sock.bind(("", self.port))
                membership = struct.pack(
                    "4s4s", socket.inet_aton(self.address), socket.inet_aton("0.0.0.0")
                )
                sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
            else:
                sock.bind((self.address, self.port))
        except OSError as error:
            sock.close()
            raise OSError(
                f"bridge status port {self.address}:{self.port} cannot be bound ({error}); "
                "it is the frame port + 1"
            ) from None
        sock.settimeout(0.1)
        self._socket = sock
        self._stopping.clear()
        self._thread = threading.Thread(target=self._run, name="lucy-bridge-status", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._socket is not None:
            self._socket.close()
            self._socket = None

    def _run(self) -> None:
        sock = self._socket
        while not self._stopping.is_set():
            try:
                data, sender = sock.recvfrom(MAX_STATUS_BYTES)
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                status = json.loads(data.decode("utf-8"))
                if not isinstance(status, dict) or status.get("format") != STATUS_FORMAT:
                    raise ValueError("not a bridge status object")
            except (ValueError, UnicodeDecodeError, RecursionError):
                self.malformed += 1
                continue
            self._offer(sender[0], status, time.monotonic())

    def _source_host(self) -> str | None:
        source = self.source
        return source() if callable(source) else source

    def _offer(self, host: str, status: dict, arrival: float) -> None:
        """A status object from ``host``: kept when ``host`` is the source, held when the
        source is not known yet, refused (counted) otherwise."""
        expected = self._source_host() if self.source is not None else host
        with self._lock:
            if expected is None:
                self._pending = (host, status, arrival)  # only the newest: bounded
            elif host == expected:
                self.received += 1
                self._latest = (status, arrival)
                self._pending = None
            else:
                self.refused += 1

    def latest(self) -> tuple[dict, float] | None:
        """The newest status accepted and its arrival (monotonic seconds), or None."""
        with self._lock:
            pending = self._pending
        if pending is not None:
            expected = self._source_host()
            if expected is not None:
                with self._lock:
                    if self._pending is pending:
                        self._pending = None
                        if pending[0] == expected:
                            self.received += 1
                            if self._latest is None or self._latest[1] < pending[2]:
                                self._latest = (pending[1], pending[2])
                        else:
                            self.refused += 1
        with self._lock:
            return self._latest

    def performer_profiles(self) -> dict:
        """Device name -> profile dict of the bridge's virtual performers (may be empty;
        profiles outside the performer limits left out)."""
        latest = self.latest()
        performers = latest[0].get("performers") if latest else None
        if not isinstance(performers, dict):
            return {}
        return {name: p for name, p in performers.items() if plausible_profile(p) is not None}

    def implausible_profiles(self) -> int:
        """How many profiles the newest status carries that are outside the performer
        limits (left out of :meth:`cast` and :meth:`performer_profiles`)."""
        latest = self.latest()
        if not latest:
            return 0
        table = latest[0]
        entries = table.get("cast") if isinstance(table.get("cast"), list) else []
        profiles = [e.get("profile") for e in entries if isinstance(e, dict)]
        performers = table.get("performers")
        if isinstance(performers, dict):
            profiles += list(performers.values())
        return sum(
            1 for p in profiles if isinstance(p, dict) and p and plausible_profile(p) is None
        )

    def timecode_now(self) -> Timecode | None:
        """The bridge's studio timecode now: its newest status's ``timecode.current``
        label (the newest frame's) moved on by the whole frames since the status arrived
        (at most half a second), or None without one (no status yet, a bridge from before
        the studio clock, a label that does not parse)."""
        latest = self.latest()
        table = latest[0].get("timecode") if latest else None
        if not isinstance(table, dict):
            return None
        try:
            current = Timecode.parse(table.get("current"), table.get("rate"))
        except TimecodeError:
            return None
        elapsed_ns = int((time.monotonic() - latest[1]) * 1e9)
        return current + current.rate.frame_at_ns(max(elapsed_ns, 0))

    def frame_grid(self) -> FrameGrid | None:
        """The studio's frame clock the bridge announces (its status's ``timecode.grid``),
        or None without one (no status yet, a bridge from before the grid, a malformed
        grid). Read once per status datagram: the tick asks on every frame."""
        latest = self.latest()
        cached_for, grid = self._grid_cache
        if latest is cached_for:
            return grid
        table = latest[0].get("timecode") if latest else None
        grid = None
        if isinstance(table, dict) and "grid" in table:
            try:
                grid = FrameGrid.from_dict(table["grid"], "bridge status timecode.grid")
            except TimecodeError:
                grid = None
        self._grid_cache = (latest, grid)
        return grid

    def cast(self) -> dict[int, dict]:
        """Performer id -> ``{"name", "devices", "profile"}`` from the status's ``cast``
        (several performers on one stream); a bridge from before the cast: performer 0
        with the first virtual performer's profile, if any (empty without a status)."""
        latest = self.latest()
        if not latest:
            return {}
        return cast_of(latest[0])


def plausible_profile(profile) -> dict | None:
    """``profile`` when it is a profile object within the performer limits
    (:func:`..common.plausibility.profile_size_problem`), else None."""
    if not isinstance(profile, dict) or not profile:
        return None
    if profile_size_problem(profile.get("height"), profile.get("segments")) is not None:
        return None
    return profile


def cast_of(table: dict) -> dict[int, dict]:
    """The cast (performer id -> entry) of a status datagram or take header (see
    :meth:`BridgeStatusListener.cast`); malformed entries are left out, and a profile
    outside the performer limits (:func:`plausible_profile`) is None."""
    entries = table.get("cast")
    if isinstance(entries, list):
        cast = {}
        for entry in entries:
            if (
                isinstance(entry, dict)
                and isinstance(entry.get("id"), int)
                and not isinstance(entry.get("id"), bool)
            ):
                devices = entry.get("devices")
                cast[entry["id"]] = {
                    "name": str(entry.get("name", f"performer {entry['id']}")),
                    "devices": list(devices) if isinstance(devices, list) else [],
                    "profile": plausible_profile(entry.get("profile")),
                }
        return cast
    performers = table.get("performers")
    profile = None
    if isinstance(performers, dict):
        profile = next((p for p in performers.values() if plausible_profile(p)), None)
    return {0: {"name": "performer", "devices": [], "profile": profile}}
