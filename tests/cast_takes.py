"""Takes of several performers on one stream, written frame by frame, for the tests of
the per-performer read, bake and calibration.

The bridge that emits several performers is built elsewhere; these takes follow the
contract it keeps (``docs/take-format.md``): every clock cycle sends one frame per
performer, in id order, each with its own consecutive sequence number and the cycle's
capture time, studio time and timecode, each carrying the studio camera; the header's
``"cast"`` lists the performers. The project's modules are passed in (``take``, ``wire``:
the pure tests' ``lucy_live.common`` or the extension's, through ``ext_module``), so that
both sides use the helper without loading the project under a second name.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

START_NS = 7_000_000_000  # the first cycle's capture time (bridge monotonic ns)
STUDIO_START_NS = 1_798_243_200_000_000_000  # 2026-12-26 00:00 UTC, ns since the epoch


@dataclass
class Performance:
    """One performer's samples at the cycles' times: ``positions`` (N, 7, 3) metres,
    ``orientations`` (N, 7, 4) (w, x, y, z), ``valid`` (N, 7), ``strain`` (N, 9) raw."""

    performer: int
    positions: np.ndarray
    orientations: np.ndarray
    valid: np.ndarray
    strain: np.ndarray

    @classmethod
    def of(cls, performer: int, samples) -> Performance:
        """From a ``SensorSamples`` (a virtual performer's ``sample(times)``)."""
        return cls(
            performer, samples.positions, samples.orientations, samples.valid, samples.strain
        )


def still(performer: int, cycles: int, x: float) -> Performance:
    """A performer standing still, every point at ``x`` metres along X (a marker of whose
    frame it is) and rising 1 mm a cycle."""
    positions = np.zeros((cycles, 7, 3))
    positions[..., 0] = x
    positions[..., 2] = np.arange(cycles)[:, None] * 0.001
    orientations = np.zeros((cycles, 7, 4))
    orientations[..., 0] = 1.0
    valid = np.ones((cycles, 7), bool)
    return Performance(performer, positions, orientations, valid, np.full((cycles, 9), 0.5))


def write_cast_take(
    path,
    take,
    wire,
    performances: Sequence[Performance],
    header: dict,
    *,
    rate_hz: float = 60.0,
    timecode_of: Callable[[int], object] | None = None,
    stray: dict[int, int] | None = None,
    encode: Callable | None = None,
) -> int:
    """Write a take of ``performances`` (the same number of cycles each), interleaved one
    frame per performer per cycle, with ``header`` (its ``"cast"``, ``"performers"``).

    ``timecode_of(k)``: cycle k's timecode (None: the frames carry none). ``stray``: cycle
    -> performer id of one more frame sent in that cycle (an id the cast may not have),
    copying the first performance's values. ``encode``: the datagram encoder (default
    ``wire.encode``; ``tests.wire_v1.encode_v1`` for a v1 take, which has no performer ids).
    Returns the number of frames written."""
    encode = encode or wire.encode
    stray = stray or {}
    cycles = len(performances[0].positions)
    sequence = 0
    with take.TakeWriter(path, header) as writer:
        for k in range(cycles):
            capture = START_NS + round(k * 1e9 / rate_hz)
            extra = [(stray[k], performances[0])] if k in stray else []
            for performer, performance in [(p.performer, p) for p in performances] + extra:
                frame = wire.Frame(sequence=sequence, capture_time_ns=capture)
                frame.sent_time_ns = capture + 1_000_000
                frame.positions[:] = np.nan_to_num(performance.positions[k])
                frame.orientations[:] = np.nan_to_num(performance.orientations[k])
                frame.orientations[~performance.valid[k]] = (1.0, 0.0, 0.0, 0.0)
                frame.status[:] = np.where(
                    performance.valid[k], wire.STATUS_OK, wire.STATUS_LOST
                ).astype(np.uint8)
                frame.strain = np.asarray(performance.strain[k], dtype=np.float32)
                frame.strain_status = wire.STATUS_OK
                frame.camera = wire.CameraState(
                    pan=0.1 * k, position=(0.0, -4.0, 1.5), zoom=1000 + k, focus=2000
                )
                frame.studio_time_ns = STUDIO_START_NS + (capture - START_NS)
                frame.timecode = None if timecode_of is None else timecode_of(k)
                frame.performer = performer
                writer.append_frame(encode(frame))
                sequence += 1
    return sequence


def cast_entry(performer: int, name: str, devices: list[str], profile: dict | None) -> dict:
    """One entry of a header's ``"cast"`` (the contract's form)."""
    return {"id": performer, "name": name, "devices": devices, "profile": profile}
