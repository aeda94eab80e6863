"""The live session's three delays and the rule that turns them into capture times.

Video, the camera head's tracking and the lens encoders reach the studio with different
latencies, so the live session shows the body, the camera pose and the lens each a
number of frames (at the scene's rate, fractional allowed) behind "now". The bake of a
live recording keys the camera pose and the lens at the same capture times relative to
the body, so the baked take lines up as it did live. Plain Python: no numpy, no Blender.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


class DelayError(ValueError):
    """A delays document that is not three numbers of frames (names the field)."""


@dataclass(frozen=True)
class LiveDelays:
    """How far behind "now" each stream is taken, in frames at the scene's rate."""

    body_frames: float = 2.0
    camera_frames: float = 2.0
    lens_frames: float = 2.0

    def to_dict(self) -> dict:
        """``{"body_frames": f, "camera_frames": f, "lens_frames": f}`` (frames at the
        scene's rate), the form the control channel carries."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict) -> LiveDelays:
        """The inverse of :meth:`to_dict`; :class:`DelayError` names the field. Each delay
        is a finite number of frames, 0 or more (a missing one is an error too)."""
        if not isinstance(data, dict):
            raise DelayError(
                f"delays: expected an object of body_frames, camera_frames, lens_frames, "
                f"got {type(data).__name__}"
            )
        values = {}
        for f in fields(cls):
            value = data.get(f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DelayError(f"delays.{f.name}: expected a number of frames, got {value!r}")
            if not math.isfinite(value) or value < 0:
                raise DelayError(
                    f"delays.{f.name}: expected a finite number of frames, 0 or more, got {value!r}"
                )
            values[f.name] = float(value)
        return cls(**values)

    def behind_now_s(self, frame_s: float) -> tuple[float, float, float]:
        """(body, camera pose, lens): seconds behind "now" each is taken, for frames of
        ``frame_s`` seconds."""
        return (
            self.body_frames * frame_s,
            self.camera_frames * frame_s,
            self.lens_frames * frame_s,
        )

    def after_body_s(self, frame_s: float) -> tuple[float, float]:
        """(camera pose, lens): seconds of capture time each is taken after the body frame
        shown with it (negative: before it). A smaller delay is a later capture time."""
        # Frames first, then seconds: the numbers the bake has always keyed with.
        return (
            (self.body_frames - self.camera_frames) * frame_s,
            (self.body_frames - self.lens_frames) * frame_s,
        )

    def lead_before_body_s(self, frame_s: float) -> float:
        """How much earlier than the body frame the camera pose or the lens is taken, in
        seconds (0 when neither is): a recording must reach that far back to key them."""
        frames = max(
            0.0, self.camera_frames - self.body_frames, self.lens_frames - self.body_frames
        )
        return frames * frame_s
