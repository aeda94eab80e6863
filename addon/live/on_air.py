"""What the live session tells the director: its on-air state, every device's health and
the capture -> shown latency. Pure functions of what arrived and when (no bpy, no clock
read here: every time is passed in), so the tick, the Live panel and ``lucy live
--summary`` say the same thing and tests drive them with fabricated clocks.

Clocks: ``*_ns`` arguments are this machine's ``time.monotonic_ns()`` (arrivals, shows);
a latency is a duration in ns. Memory is bounded: :class:`ShownLatency` keeps at most
:data:`~.stats.LATENCY_SAMPLES` shows, :func:`device_lines` at most
:data:`MAX_BRIDGE_DEVICES` bridge devices, each line at most :data:`MAX_LINE_CHARS`.

The on-air state (:func:`judge`), from the newest frame's arrival, the last pose applied
and how many body points of the frame to show are usable (status ok or warning):

- ``waiting``: no frame has arrived yet (nothing is shown);
- ``live``: frames arrive (the newest is younger than ``stale_after_s``) and the frame to
  show has at least one usable body point: the pose is solved and applied;
- ``holding``: the last pose applied stays on screen, since ``since_ns`` (when it was
  applied), because frames stopped less than ``lost_after_s`` ago or every body point of
  the frame is stale or lost; nothing is applied;
- ``no signal``: no frame for ``lost_after_s`` (``since_ns``: the newest frame's arrival),
  or every point lost before any pose was applied; the last pose, if any, is held;
- ``error``: the session cannot drive (its message says why);
- ``stopped``: no session.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Final

import numpy as np

from ...common import wire
from ...common.body import BODY_POINTS
from .stats import LATENCY_SAMPLES, POINT_LOST, POINT_OK, POINT_STALE, WINDOW_NS

WAITING: Final = "waiting"
LIVE: Final = "live"
HOLDING: Final = "holding"
NO_SIGNAL: Final = "no signal"
ERROR: Final = "error"
STOPPED: Final = "stopped"

DEVICE_NONE: Final = "none"  # a device the stream does not carry
MAX_BRIDGE_DEVICES: Final = 16  # bridge devices listed; one more line counts the rest
MAX_LINE_CHARS: Final = 160  # a panel line (a forged status cannot make a longer one)
BRIDGE_STATUS_SILENT_S: Final = 2.0  # the bridge sends its status twice a second
_FIELD_CHARS: Final = 48  # a device's name or kind, from the network


@dataclass(frozen=True)
class OnAir:
    """One on-air verdict: ``state`` (see the module docstring), ``since_ns`` (local
    monotonic ns: holding, when the pose held was applied; no signal, when the newest
    frame arrived; else None), ``reason`` (why it holds, or the error) and ``show``
    (whether the tick may apply a pose)."""

    state: str
    since_ns: int | None = None
    reason: str = ""
    show: bool = False
    newest_ns: int | None = None  # the newest frame's arrival (local monotonic ns)
    held_ns: int | None = None  # when the pose on screen was applied (None: none yet)

    @classmethod
    def error(cls, message: str) -> OnAir:
        return cls(ERROR, reason=message)

    def line(self, now_ns: int) -> str:
        """The panel's headline at ``now_ns``, e.g. ``holding the last pose since 0.51 s
        ago: no frame for 0.50 s``."""
        if self.state == LIVE:
            return LIVE
        if self.state == ERROR:
            return f"error: {self.reason}"
        if self.state == HOLDING:
            return f"holding the last pose since {_ago(self.since_ns, now_ns)} ago: {self.reason}"
        if self.state == NO_SIGNAL:
            line = (
                f"no signal: {self.reason}"
                if self.reason
                else f"no signal for {(now_ns - self.since_ns) / 1e9:.1f} s"
            )
            if self.held_ns is None:
                return f"{line} (nothing shown yet)"
            return f"{line} (the last pose, {(now_ns - self.held_ns) / 1e9:.1f} s old, is held)"
        return f"{self.state}: {self.reason}" if self.reason else self.state


def _ago(since_ns: int | None, now_ns: int) -> str:
    return "?" if since_ns is None else f"{(now_ns - since_ns) / 1e9:.2f} s"


def judge(
    newest_arrival_ns: int | None,
    last_applied_ns: int | None,
    usable_points: int,
    now_ns: int,
    stale_after_s: float,
    lost_after_s: float,
) -> OnAir:
    """The on-air state at ``now_ns`` (see the module docstring). ``usable_points``: body
    points of the frame the tick would show whose status is ok or warning (0-7)."""
    if newest_arrival_ns is None:
        return OnAir(WAITING, reason="no frame yet")
    silent_s = (now_ns - newest_arrival_ns) / 1e9
    times = {"newest_ns": newest_arrival_ns, "held_ns": last_applied_ns}
    if silent_s > lost_after_s or (silent_s > stale_after_s and last_applied_ns is None):
        reason = "" if silent_s > lost_after_s else f"no frame for {silent_s:.2f} s"
        return OnAir(NO_SIGNAL, newest_arrival_ns, reason, **times)
    if silent_s > stale_after_s:
        return OnAir(HOLDING, last_applied_ns, f"no frame for {silent_s:.2f} s", **times)
    if usable_points <= 0:
        reason = "every body point stale or lost"
        if last_applied_ns is None:
            return OnAir(NO_SIGNAL, newest_arrival_ns, reason, **times)
        return OnAir(HOLDING, last_applied_ns, reason, **times)
    return OnAir(LIVE, show=True, **times)


class ShownLatency:
    """Capture -> shown of the newest shows: (shown local monotonic ns, latency ns), at
    most ``size`` kept (bounded under any tick rate). The latency of a show is the moment
    its pose was written minus the capture (free) or studio (locked) time of the frame
    shown, on the frame's clock: the delay, plus the tick's own lateness and cost."""

    def __init__(self, size: int = LATENCY_SAMPLES) -> None:
        self._samples: collections.deque[tuple[int, int]] = collections.deque(maxlen=size)

    def __len__(self) -> int:
        return len(self._samples)

    def add(self, shown_ns: int, latency_ns: int) -> None:
        self._samples.append((shown_ns, latency_ns))

    def last_second(self, now_ns: int) -> tuple[float | None, float | None, int]:
        """(median ms, p95 ms, shows) of the shows in the second before ``now_ns``."""
        cutoff = now_ns - WINDOW_NS
        values = [latency for shown, latency in self._samples if cutoff <= shown <= now_ns]
        if not values:
            return None, None, 0
        array = np.array(values, dtype=np.float64) / 1e6
        return float(np.percentile(array, 50)), float(np.percentile(array, 95)), len(values)

    def line(self, now_ns: int) -> str:
        median, p95, count = self.last_second(now_ns)
        if median is None:
            return "capture -> shown: nothing shown in the last second"
        return f"capture -> shown {median:.0f}/{p95:.0f} ms (median/p95, {count} shown in 1 s)"


@dataclass(frozen=True)
class DeviceLine:
    """One device's health for the panel: ``device`` (``body points``, ``camera``,
    ``strain``, ``bridge NAME``), ``state`` (``ok``, ``stale``, ``lost``, ``none``: not on
    the stream) and the line's ``text``."""

    device: str
    state: str
    text: str


def _short(value, limit: int = _FIELD_CHARS) -> str:
    text = " ".join(str(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _line(device: str, state: str, text: str) -> DeviceLine:
    if len(text) > MAX_LINE_CHARS:
        text = text[: MAX_LINE_CHARS - 3] + "..."
    return DeviceLine(device, state, text)


def _body_line(points: tuple[str, ...], performer: str = "") -> DeviceLine:
    counts = {kind: sum(1 for p in points if p == kind) for kind in (POINT_OK, POINT_STALE)}
    lost = [name for name, p in zip(BODY_POINTS, points, strict=False) if p == POINT_LOST]
    device = f"{_short(performer)} body points" if performer else "body points"
    text = f"{device}: {counts[POINT_OK]} live, {counts[POINT_STALE]} stale, {len(lost)} lost"
    if lost:
        text += f" (lost: {', '.join(lost)})"
    state = POINT_LOST if lost else POINT_STALE if counts[POINT_STALE] else POINT_OK
    return _line(device, state, text)


def _block_line(device: str, health: str, carried: bool) -> DeviceLine:
    if not carried and health == POINT_LOST:
        return _line(device, DEVICE_NONE, f"{device}: not on the stream")
    return _line(device, health, f"{device}: {health}")


def _bridge_device(entry: dict, age: str) -> DeviceLine:
    name = _short(entry.get("name", "?"))
    kind = _short(entry.get("kind", "?"))
    head = f"bridge {name} ({kind})"
    if entry.get("connected") is True:
        counts = ", ".join(
            f"{entry[key]} {key}"
            for key in ("records", "errors", "rejected")
            if isinstance(entry.get(key), int) and not isinstance(entry.get(key), bool)
        )
        text = f"{head}: connected" + (f", {counts}" if counts else "") + age
        return _line(f"bridge {name}", POINT_OK, text)
    error = _short(entry.get("last_error") or "", 96)
    text = f"{head}: disconnected" + (f": {error}" if error else "") + age
    return _line(f"bridge {name}", POINT_LOST, text)


def _bridge_lines(status: dict | None, status_age_s: float | None) -> list[DeviceLine]:
    if status is None or status_age_s is None:
        return [_line("bridge", DEVICE_NONE, "bridge: no status received (frame port + 1)")]
    lines = []
    age = ""
    if status_age_s > BRIDGE_STATUS_SILENT_S:
        lines.append(
            _line(
                "bridge",
                POINT_LOST,
                f"bridge: no status for {status_age_s:.1f} s (is the bridge running?)",
            )
        )
        age = f" (last heard {status_age_s:.1f} s ago)"
    devices = status.get("devices")
    devices = devices if isinstance(devices, list) else []
    for entry in devices[:MAX_BRIDGE_DEVICES]:
        if isinstance(entry, dict):
            lines.append(_bridge_device(entry, age))
        else:
            lines.append(_line("bridge ?", DEVICE_NONE, f"bridge: unreadable device entry{age}"))
    if len(devices) > MAX_BRIDGE_DEVICES:
        more = len(devices) - MAX_BRIDGE_DEVICES
        lines.append(_line("bridge", DEVICE_NONE, f"bridge: {more} more devices"))
    return lines


def device_lines(
    point_status: tuple[str, ...],
    strain_status: str,
    camera_status: str,
    newest: wire.Frame | None,
    bridge_status: dict | None,
    bridge_status_age_s: float | None,
    other_performers: tuple[tuple[str, tuple[str, ...]], ...] = (),
) -> list[DeviceLine]:
    """The health of every device: the body points (n live/stale/lost, the lost named),
    the camera and the strain block (``not on the stream`` when the newest frame carries
    none), from :meth:`..live.LiveReceiver.stats`'s ``point_status``, ``strain_status``,
    ``camera_status``; then the bridge's own status of each of its devices (connected,
    records, errors, rejected; or disconnected and its last error), from its newest
    status datagram (``bridge_status``, received ``bridge_status_age_s`` seconds ago;
    None: none received). ``other_performers``: (label, point_status) of every further
    performer a character is driven by, one body line each after the first performer's
    (``"<label> body points: ..."``). Never raises on a malformed status: unreadable
    fields are left out."""
    camera_carried = newest is not None and newest.camera is not None
    strain_carried = newest is not None and newest.strain_status != wire.STATUS_ABSENT
    return [
        _body_line(point_status),
        *(_body_line(points, label) for label, points in other_performers),
        _block_line("camera", camera_status, camera_carried),
        _block_line("strain", strain_status, strain_carried),
        *_bridge_lines(bridge_status, bridge_status_age_s),
    ]


def summary(verdict: OnAir, devices: list[DeviceLine], shown: ShownLatency, now_ns: int) -> dict:
    """The same as plain data, for ``lucy live --summary``: ``on_air`` (the state),
    ``on_air_line``, ``devices`` (``{"device", "state", "text"}`` each) and
    ``capture_to_shown_ms`` (``{"median", "p95", "shown"}`` over the last second)."""
    median, p95, count = shown.last_second(now_ns)
    return {
        "on_air": verdict.state,
        "on_air_line": verdict.line(now_ns),
        "devices": [{"device": d.device, "state": d.state, "text": d.text} for d in devices],
        "capture_to_shown_ms": {"median": median, "p95": p95, "shown": count},
    }
