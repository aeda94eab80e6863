"""Take files stamped with studio timecode, written with the project's own ``TakeWriter``
and wire encoder (for the ``lucy takes`` and timeline tests; pure side)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lucy_live.common import take, wire
from lucy_live.common.timecode import Rate, Timecode

from ..wire_v1 import encode_v1


def timed_frame(k: int, start: Timecode, per_frame: int = 1, performer: int = 0) -> wire.Frame:
    """Frame ``k`` of a take whose bridge runs ``per_frame`` frames to a timecode frame:
    captured ``k / (fps * per_frame)`` s after 5 s of monotonic time, its timecode
    ``start + k // per_frame``, a studio time on 2026-12-24 and ``performer``."""
    fps = start.rate.fps * per_frame
    capture_ns = 5_000_000_000 + int(k * 1_000_000_000 / fps)
    frame = wire.Frame(sequence=k, capture_time_ns=capture_ns)
    frame.positions[:, 2] = 1.0 + 0.001 * k
    frame.status[:] = wire.STATUS_OK
    frame.studio_time_ns = 1_798_070_400_000_000_000 + start.start_ns() + capture_ns
    frame.timecode = start + k // per_frame
    frame.performer = performer
    return frame


def write_timed_take(
    folder: Path,
    slate: str,
    rate: Rate,
    start: str,
    frames: int,
    per_frame: int = 1,
    performers: tuple[int, ...] = (0,),
) -> Path:
    """A take named ``SLATE_HH-MM-SS-FF.take`` in ``folder`` (``common.take.new_take_path``)
    of ``frames`` frames from timecode ``start`` at ``rate``, its header's ``timecode``
    table as the bridge writes it; the performers take turns frame by frame."""
    first = Timecode.parse(start, rate)
    path = take.new_take_path(folder, slate, first)
    header = {"timecode": {"rate": str(rate), "source": "free-run", "start": start}}
    with take.TakeWriter(path, {**header, "wire_version": 2}) as writer:
        for k in range(frames):
            performer = performers[k % len(performers)]
            writer.append_frame(wire.encode(timed_frame(k, first, per_frame, performer)))
    return path


def write_v1_take(path: Path, frames: int) -> Path:
    """A take recorded before wire v2: ``frames`` v1 frames at 60 Hz, no timecode."""
    with take.TakeWriter(path, {"wire_version": 1}) as writer:
        for k in range(frames):
            frame = wire.Frame(sequence=k, capture_time_ns=5_000_000_000 + k * 16_666_667)
            frame.positions[:, 2] = np.float64(1.0)
            frame.status[:] = wire.STATUS_OK
            writer.append_frame(encode_v1(frame))
    return path
