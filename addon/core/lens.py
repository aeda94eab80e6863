"""Lens tables and studio-camera poses from FreeD tracking (numpy only).

FreeD reports zoom and focus as raw encoder counts. As in broadcast practice (Unreal Live
Link FreeD): the count is normalised over the encoder's range, ``(raw - min) / (max -
min)``, optionally inverted, and a lens calibration table maps the normalised value to
focal length (mm) and to focus distance (m), interpolated linearly between rows.

Camera pose: FreeD axes are right-handed with Z up, like Blender's. Pan is measured from
+Y, positive clockwise seen from above; tilt is positive up; roll positive clockwise seen
from behind. A Blender camera looks down its local -Z with local +Y up.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from ...common import rotation_arrays as quat
from ...common import rotation_floats as rotations


class LensTableError(ValueError):
    """A lens table that cannot be used; the message names the table, row and reason."""


@dataclass(frozen=True)
class EncoderRange:
    """Raw encoder counts at the two ends of travel (e.g. Panasonic 0x555..0xFFF)."""

    minimum: int = 0
    maximum: int = 0xFFFF
    inverted: bool = False

    def normalise(self, raw) -> np.ndarray:
        """Raw counts to [0, 1] (clamped): 0 at ``minimum`` (wide / near), 1 at ``maximum``."""
        if self.maximum == self.minimum:
            raise LensTableError(f"encoder range {self.minimum}..{self.maximum} is empty")
        t = (np.asarray(raw, dtype=float) - self.minimum) / (self.maximum - self.minimum)
        t = np.clip(t, 0.0, 1.0)
        return 1.0 - t if self.inverted else t


@dataclass(frozen=True)
class LensTable:
    """Rows of (normalised encoder value, output value), strictly increasing inputs.

    ``name`` says what it maps (e.g. "zoom -> focal length (mm)") for error messages.
    Values between rows interpolate linearly; beyond the ends they hold the end value
    (a lens cannot zoom past its travel).
    """

    name: str
    inputs: tuple[float, ...]
    outputs: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.inputs) != len(self.outputs) or len(self.inputs) < 2:
            raise LensTableError(
                f"lens table {self.name!r}: needs at least 2 rows of (input, output), "
                f"got {len(self.inputs)} inputs and {len(self.outputs)} outputs"
            )
        for row, (a, b) in enumerate(zip(self.inputs, self.outputs, strict=True)):
            if not (np.isfinite(a) and np.isfinite(b)):
                raise LensTableError(f"lens table {self.name!r}, row {row}: not a finite number")
        for row in range(1, len(self.inputs)):
            if self.inputs[row] <= self.inputs[row - 1]:
                raise LensTableError(
                    f"lens table {self.name!r}, row {row}: input {self.inputs[row]} does not "
                    f"increase over row {row - 1} ({self.inputs[row - 1]})"
                )

    def __call__(self, normalised) -> np.ndarray:
        return np.interp(np.asarray(normalised, dtype=float), self.inputs, self.outputs)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "rows": [list(r) for r in zip(self.inputs, self.outputs, strict=True)],
        }

    @classmethod
    def from_json(cls, data: dict) -> LensTable:
        try:
            rows = data["rows"]
            return cls(
                str(data["name"]),
                tuple(float(r[0]) for r in rows),
                tuple(float(r[1]) for r in rows),
            )
        except (KeyError, TypeError, IndexError, ValueError) as error:
            raise LensTableError(
                f"lens table JSON: expected {{'name': str, 'rows': [[input, output], ...]}} "
                f"({error})"
            ) from None


def _default_zoom_table() -> LensTable:
    # A typical 20x broadcast zoom (8.5-170 mm): focal length grows roughly exponentially
    # with zoom-encoder travel.
    t = np.linspace(0.0, 1.0, 9)
    return LensTable("zoom -> focal length (mm)", tuple(t), tuple(8.5 * 20.0**t))


def _default_focus_table() -> LensTable:
    # Near focus 0.8 m to infinity (capped at 1000 m): distance grows fast near the end.
    t = np.linspace(0.0, 1.0, 9)
    distance = 0.8 / np.maximum(1.0 - t * 0.9992, 1e-6)
    return LensTable("focus -> focus distance (m)", tuple(t), tuple(np.minimum(distance, 1000.0)))


def _no_nodal_shift() -> LensTable:
    return LensTable("zoom -> entrance pupil shift (m)", (0.0, 1.0), (0.0, 0.0))


PANASONIC_RANGE = EncoderRange(0x555, 0xFFF)
"""Panasonic PTZ heads report zoom and focus over 0x555..0xFFF (PROTOCOLS.md); the
embedded emulated studio's camera does too, so it is the default."""


@dataclass(frozen=True)
class LensCalibration:
    """Everything a studio calibrates to turn FreeD tracking into a Blender camera.

    ``mount_offset_m``: where the lens's entrance pupil sits from the point the FreeD
    head reports, at the widest zoom, in the camera's own axes (x right, y up, z towards
    the back of the camera; metres). ``nodal_shift``: how far the entrance pupil moves
    forward along the optical axis as the lens zooms (normalised zoom -> metres): the
    point a virtual camera must sit at so that virtual objects do not swim against the
    real picture while zooming."""

    zoom_range: EncoderRange = PANASONIC_RANGE
    focus_range: EncoderRange = PANASONIC_RANGE
    focal_length: LensTable = field(default_factory=_default_zoom_table)
    focus_distance: LensTable = field(default_factory=_default_focus_table)
    sensor_width_mm: float = 9.59  # 2/3-inch broadcast sensor, 16:9 active width
    mount_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    nodal_shift: LensTable = field(default_factory=_no_nodal_shift)

    def camera_location(self, pivot_m, orientation, zoom_counts) -> np.ndarray:
        """(N, 3) Blender camera location (the entrance pupil) from the FreeD position
        ``pivot_m`` (N, 3), the camera object's rotation (N, 4) (w, x, y, z) and zoom."""
        shift = self.nodal_shift(self.zoom_range.normalise(zoom_counts))
        local = np.zeros((len(np.atleast_1d(shift)), 3)) + np.asarray(self.mount_offset_m)
        local[:, 2] -= shift  # forward is the camera's -Z
        return np.asarray(pivot_m, dtype=float) + quat.rotate(orientation, local)

    def camera_one(self, pan, tilt, roll, position, zoom, focus):
        """One frame of :meth:`camera_location` and the lens, on floats (the live tick):
        (location (x, y, z) m, rotation (w, x, y, z), focal length mm, focus distance m)
        from FreeD degrees, metres and raw counts. ``tests/addon/core/test_lens.py`` holds
        it equal to the array path."""
        rotation = freed_camera_orientation_one(pan, tilt, roll)
        zoom_t = _normalised_one(self.zoom_range, zoom)
        focus_t = _normalised_one(self.focus_range, focus)
        shift = float(np.interp(zoom_t, self.nodal_shift.inputs, self.nodal_shift.outputs))
        mx, my, mz = self.mount_offset_m
        offset = rotations.quat_rotate(rotation, (mx, my, mz - shift))
        location = (position[0] + offset[0], position[1] + offset[1], position[2] + offset[2])
        focal = float(np.interp(zoom_t, self.focal_length.inputs, self.focal_length.outputs))
        distance = float(
            np.interp(focus_t, self.focus_distance.inputs, self.focus_distance.outputs)
        )
        return location, rotation, focal, distance

    def focal_length_mm(self, zoom_counts) -> np.ndarray:
        return self.focal_length(self.zoom_range.normalise(zoom_counts))

    def focus_distance_m(self, focus_counts) -> np.ndarray:
        return self.focus_distance(self.focus_range.normalise(focus_counts))

    def to_json(self) -> str:
        return json.dumps(
            {
                "zoom_range": vars(self.zoom_range),
                "focus_range": vars(self.focus_range),
                "focal_length": self.focal_length.to_json(),
                "focus_distance": self.focus_distance.to_json(),
                "sensor_width_mm": self.sensor_width_mm,
                "mount_offset_m": list(self.mount_offset_m),
                "nodal_shift": self.nodal_shift.to_json(),
            },
            sort_keys=True,
        )

    @classmethod
    def from_json(cls, text: str) -> LensCalibration:
        """The inverse of :meth:`to_json`; raises :class:`LensTableError` naming the key."""
        try:
            data = json.loads(text) if isinstance(text, str) else dict(text)
        except json.JSONDecodeError as error:
            raise LensTableError(f"lens calibration JSON: {error}") from None
        try:
            return cls(
                zoom_range=EncoderRange(**data["zoom_range"]),
                focus_range=EncoderRange(**data["focus_range"]),
                focal_length=LensTable.from_json(data["focal_length"]),
                focus_distance=LensTable.from_json(data["focus_distance"]),
                sensor_width_mm=float(data["sensor_width_mm"]),
                mount_offset_m=_three_floats(data.get("mount_offset_m", (0.0, 0.0, 0.0))),
                nodal_shift=LensTable.from_json(data["nodal_shift"])
                if "nodal_shift" in data
                else _no_nodal_shift(),
            )
        except (KeyError, TypeError) as error:
            raise LensTableError(
                f"lens calibration JSON: missing or malformed {error}; expected the keys "
                "zoom_range, focus_range, focal_length, focus_distance, sensor_width_mm "
                "(optional: mount_offset_m [x, y, z] m, nodal_shift)"
            ) from None

    @classmethod
    def from_header(cls, header: dict) -> LensCalibration:
        """The lens calibration a take's header carries (``header["lens"]``, the
        :meth:`to_json` document), or the default when it has none."""
        lens = header.get("lens")
        return cls.from_json(lens) if lens else cls()


def _normalised_one(encoder: EncoderRange, raw: float) -> float:
    """:meth:`EncoderRange.normalise` of one count, on floats."""
    if encoder.maximum == encoder.minimum:
        raise LensTableError(f"encoder range {encoder.minimum}..{encoder.maximum} is empty")
    t = (float(raw) - encoder.minimum) / (encoder.maximum - encoder.minimum)
    t = min(max(t, 0.0), 1.0)
    return 1.0 - t if encoder.inverted else t


def freed_camera_orientation_one(pan_deg: float, tilt_deg: float, roll_deg: float):
    """:func:`freed_camera_orientation` of one reading, on floats: (w, x, y, z)."""
    body = rotations.quat_multiply(
        rotations.quat_multiply(
            rotations.quat_from_axis_angle((0.0, 0.0, 1.0), -math.radians(pan_deg)),
            rotations.quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(tilt_deg)),
        ),
        rotations.quat_from_axis_angle((0.0, 1.0, 0.0), math.radians(roll_deg)),
    )
    return rotations.quat_multiply(
        body, rotations.quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2)
    )


def _three_floats(value) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in value)
    except (TypeError, ValueError):
        raise LensTableError(
            f"lens calibration JSON: mount_offset_m {value!r}: expected [x, y, z] metres"
        ) from None
    if not all(np.isfinite((x, y, z))):
        raise LensTableError(f"lens calibration JSON: mount_offset_m {value!r} is not finite")
    return (x, y, z)


def freed_camera_orientation(pan_deg, tilt_deg, roll_deg) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z): Blender camera object rotation from FreeD angles.

    At pan = tilt = roll = 0 the camera looks along +Y with +Z up.
    """
    pan = np.radians(np.asarray(pan_deg, dtype=float))
    tilt = np.radians(np.asarray(tilt_deg, dtype=float))
    roll = np.radians(np.asarray(roll_deg, dtype=float))
    z = np.array([0.0, 0.0, 1.0])
    x = np.array([1.0, 0.0, 0.0])
    y = np.array([0.0, 1.0, 0.0])
    # FreeD body frame (X right, Y forward, Z up): clockwise pan from above is a negative
    # rotation about Z; tilt up is positive about the right axis; roll clockwise seen from
    # behind is positive about the viewing axis (right-hand rule, thumb forward).
    body = quat.multiply(
        quat.multiply(quat.from_axis_angle(z, -pan), quat.from_axis_angle(x, tilt)),
        quat.from_axis_angle(y, roll),
    )
    # The camera looks down its -Z: a quarter turn about X maps -Z to +Y and +Y to +Z.
    to_body = quat.from_axis_angle(x, np.full_like(pan, np.pi / 2))
    return quat.multiply(body, to_body)
