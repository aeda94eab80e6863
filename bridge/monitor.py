"""``lucy-bridge monitor``: frames and bridge status as they arrive, one line per interval.

Listens for wire-format frames on PORT and for the bridge's status datagrams (JSON, sent
twice a second) on PORT + 1. Latency is the frame's sent time minus its capture time
(both the bridge's monotonic clock, so valid on any machine); transit is measured only
when the monitor runs on the bridge's machine (same monotonic clock). With several
performers on the stream the line shows the cast (from the status) and each performer's
newest points.
"""

from __future__ import annotations

import json
import select
import time

from ..common import wire
from ..common.sequence import Arrival, SequenceCounter
from .text import printable
from .transports import udp

STATUS_FORMAT = "lucy-live.bridge-status"


class Monitor:
    def __init__(self, address: str = "127.0.0.1", port: int = wire.DEFAULT_PORT) -> None:
        form = "monitor --address IP --port N"
        self.frames_socket = udp.open_receiver("monitor", address, port, form, timeout_s=0.1)
        self.status_socket = udp.open_receiver("monitor", address, port + 1, form, 0.1)
        self.tracker = SequenceCounter()
        self.bad = 0
        self.window: list[tuple[float, wire.Frame]] = []
        self.status: dict | None = None
        self._previous_status: dict | None = None
        self._status_times = (0.0, 0.0)
        self.last: wire.Frame | None = None
        self.last_by_performer: dict[int, wire.Frame] = {}  # at most 255: a byte's values

    def poll(self, duration_s: float) -> None:
        deadline = time.monotonic() + duration_s
        sockets = [self.frames_socket, self.status_socket]
        while (left := deadline - time.monotonic()) > 0:
            ready, _, _ = select.select(sockets, [], [], left)
            for sock in ready:
                data, _ = sock.recvfrom(udp.MAX_DATAGRAM)
                if sock is self.status_socket:
                    try:
                        status = json.loads(data.decode("utf-8"))
                    except (UnicodeDecodeError, json.JSONDecodeError):
                        self.bad += 1
                        continue
                    status = _checked_status(status)
                    if status is None:
                        self.bad += 1
                        continue
                    self._previous_status = self.status
                    self.status = status
                    self._status_times = (self._status_times[1], time.monotonic())
                    continue
                try:
                    frame = wire.decode(data)
                except wire.WireError:
                    self.bad += 1
                    continue
                arrival, _, _ = self.tracker.classify(
                    frame.sequence, frame.capture_time_ns, frame.sent_time_ns
                )
                if arrival is Arrival.SUSPECT:  # a jump beyond plausibility: not shown
                    self.bad += 1
                    continue
                self.last = frame
                self.last_by_performer[frame.performer] = frame
                self.window.append((time.monotonic(), frame))
        cutoff = time.monotonic() - 2.0
        self.window = [(t, f) for t, f in self.window if t >= cutoff][-5000:]

    def report_line(self) -> str:
        parts = []
        if len(self.window) >= 2:
            span = self.window[-1][0] - self.window[0][0]
            rate = (len(self.window) - 1) / span if span > 0 else 0.0
            build = sorted((f.sent_time_ns - f.capture_time_ns) / 1000 for _, f in self.window)
            parts.append(f"{rate:6.1f} frames/s  build {build[len(build) // 2]:7.1f} us")
        else:
            parts.append("no frames")
        parts.append(f"lost {self.tracker.lost} late {self.tracker.late} bad {self.bad}")
        if len(self.last_by_performer) > 1:
            parts.append(
                "points "
                + " ".join(
                    f"{performer}[{_states(self.last_by_performer[performer])}]"
                    for performer in sorted(self.last_by_performer)
                )
            )
        elif self.last is not None:
            parts.append(f"points [{_states(self.last)}]")
        if self.status:
            cast = self.status.get("cast")
            if cast and len(cast) > 1:  # several performers: who is who
                parts.append(
                    "cast " + ", ".join(f"{c['id']} {printable(c['name'], 40)}" for c in cast[:16])
                )
            take_error = self.status.get("take_error")
            if take_error:  # the bridge goes on streaming, but its recording has stopped
                parts.append(f"TAKE FAILED: {printable(take_error, 120)}")
            latency = self.status.get("latency_median_us")
            if latency is not None:
                parts.append(f"read->sent {latency:.0f} us")
            clock = self.status.get("timecode")
            if clock is not None:  # the studio clock: the newest frame's label, rate, source
                parts.append(
                    f"tc {printable(clock.get('current'), 16)} {printable(clock.get('rate'), 12)} "
                    f"{printable(clock.get('source'), 16)}"
                )
            before = {d.get("name"): d for d in (self._previous_status or {}).get("devices", [])}
            span = self._status_times[1] - self._status_times[0]
            for device in self.status.get("devices", []):
                state = "up" if device.get("connected") else "DOWN"
                rate = ""
                old = before.get(device.get("name"))
                if old is not None and span > 0:
                    per_s = (device.get("records", 0) - old.get("records", 0)) / span
                    rate = f" {per_s:.0f}/s"
                over = device.get("over_rate")
                parts.append(
                    f"{printable(device.get('name'), 40)}: {state}{rate} "
                    f"{device.get('records')} rec {device.get('errors')} err"
                    + (f" {over} over rate" if over else "")
                )
        return " | ".join(parts)

    def close(self) -> None:
        self.frames_socket.close()
        self.status_socket.close()


def _states(frame: wire.Frame) -> str:
    """A frame's point statuses, one letter each: o ok, ! warning, s stale, x lost, . absent."""
    return "".join(
        "o!sx-"[min(int(s), 4)] if s != wire.STATUS_ABSENT else "." for s in frame.status
    )


_COUNTS = ("records", "errors", "bytes_skipped", "rejected", "connects", "failures", "over_rate")


def _checked_status(status) -> dict | None:
    """A status datagram's JSON if it has the documented shape (numbers where numbers
    belong), else None: a datagram is from the network, so one malformed one must be a
    count, never a crash. Names are kept as text and escaped when printed."""
    if not isinstance(status, dict) or status.get("format") != STATUS_FORMAT:
        return None
    latency = status.get("latency_median_us")
    if latency is not None and (isinstance(latency, bool) or not isinstance(latency, int | float)):
        return None
    devices = status.get("devices", [])
    if not isinstance(devices, list):
        return None
    checked = []
    for device in devices:
        if not isinstance(device, dict):
            return None
        entry = {"name": str(device.get("name", "?")), "connected": bool(device.get("connected"))}
        for key in _COUNTS:
            value = device.get(key, 0)
            if isinstance(value, bool) or not isinstance(value, int):
                return None
            entry[key] = value
        checked.append(entry)
    checked_status = {"format": STATUS_FORMAT, "latency_median_us": latency, "devices": checked}
    take_error = status.get("take_error")
    if take_error is not None:  # why the bridge's take stopped (a full disk): text only
        checked_status["take_error"] = str(take_error)
    clock = status.get("timecode")
    if isinstance(clock, dict):  # the studio clock: text only, escaped when printed
        checked_status["timecode"] = {k: str(clock.get(k)) for k in ("current", "rate", "source")}
    cast = status.get("cast", [])
    if not isinstance(cast, list):
        return None
    checked_status["cast"] = []
    for entry in cast:  # ids and names only: the profiles are the add-on's business
        if not isinstance(entry, dict):
            return None
        performer = entry.get("id")
        if isinstance(performer, bool) or not isinstance(performer, int):
            return None
        checked_status["cast"].append({"id": performer, "name": str(entry.get("name", "?"))})
    return checked_status
