"""Correspondence tables: performer's normalised value -> character's, per extremity axis.

Fifteen tables, one per extremity and axis (``hand.L.x`` ... ``head.z``, see
:mod:`.normalise` for the axes). A table is a list of rows ``(name, performer value,
character value)``; the character value of a performer value is the piecewise-linear
interpolation between the neighbouring rows, extended *linearly* beyond the first and
last rows with the table's overall slope (from its first to its last row), so a table
never clamps a reach even where its end rows happen to share a character value (two
landmarks that line up on the character but not on the performer). A table with one
row shifts by it (slope 1); an empty table is the identity.

Row names are landmarks (``LM-face``...), the paper's key poses (``spread``,
``hanging``, ``hands_together``...) or animator rows named ``user:<anything>``.

JSON form (``lucy-live.correspondence-tables`` version 1)::

    {"format": "lucy-live.correspondence-tables", "version": 1,
     "tables": {"hand.L.x": [{"name": "spread", "performer": 1.1, "character": 1.1}, ...],
                ...}}
"""

from __future__ import annotations

import bisect
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from ...common import rotation_arrays as quat

# Landmark names are part of the profile schema, defined once by the bridge.
from ...common.body import LANDMARKS
from ...common.files import FileReadError, read_json_file
from .normalise import AXES, EXTREMITIES, LimbFrames

TABLES_FORMAT: Final = "lucy-live.correspondence-tables"
TABLES_VERSION: Final = 1
TABLE_NAMES: Final = tuple(f"{e}.{a}" for e in EXTREMITIES for a in AXES)

KEY_POSES: Final = {
    "hand": ("hanging", "spread", "overhead", "forward", "hands_together"),
    "foot": ("stand", "together", "forward", "back", "side", "knee_up"),
    "head": ("upright", "nod_forward", "nod_back", "tilt_left", "tilt_right"),
}
MIN_ROW_GAP: Final = 0.02
"""Default rows closer than this (normalised units) in performer value are merged: two
rows that close would make a steep, noise-amplifying segment."""


class TableError(ValueError):
    """An invalid correspondence table; the message names the table, row and reason."""


@dataclass(frozen=True)
class Row:
    name: str
    performer: float
    character: float


def _known_row_name(name: str, table: str) -> bool:
    kind = table.split(".")[0]
    if name.startswith("user:") and len(name) > 5:
        return True
    return name in LANDMARKS or name in KEY_POSES[kind]


def row_problems(table: str, rows: list[Row]) -> list[str | None]:
    """What is wrong with each row of ``table`` (None where nothing is): the one rule set
    the tables are validated by, per row, so an editor can show each message on its row.
    A row whose performer value does not exceed the previous row's is the one flagged."""
    kind = table.split(".")[0]
    problems: list[str | None] = []
    previous = None
    for row in rows:
        problem = None
        if not isinstance(row.name, str) or not _known_row_name(row.name, table):
            problem = (
                "unknown landmark; expected a landmark (LM-...), a key pose "
                f"({', '.join(KEY_POSES[kind])}) or 'user:<name>'"
            )
        for field in ("performer", "character"):
            value = getattr(row, field)
            if problem is None and (not isinstance(value, int | float) or not math.isfinite(value)):
                problem = f"{field} value must be a finite number, got {value!r}"
        if problem is None and previous is not None and not row.performer > previous:
            problem = (
                f"performer values must be strictly increasing, {row.performer!r} follows "
                f"{previous!r}"
            )
        if isinstance(row.performer, int | float) and math.isfinite(row.performer):
            previous = row.performer
        problems.append(problem)
    return problems


class CorrespondenceTables:
    """The fifteen tables, validated, with vectorised evaluation."""

    def __init__(self, tables: dict[str, list[Row]]) -> None:
        for name in tables:
            if name not in TABLE_NAMES:
                raise TableError(
                    f"table {name!r}: unknown table; expected one of {', '.join(TABLE_NAMES)}"
                )
        self.tables = {name: list(tables.get(name, [])) for name in TABLE_NAMES}
        for name, rows in self.tables.items():
            self._validate(name, rows)
        self._compile()

    @staticmethod
    def _validate(table: str, rows: list[Row]) -> None:
        for i, problem in enumerate(row_problems(table, rows)):
            if problem is not None:
                raise TableError(f"table {table!r} row {i} ({rows[i].name!r}): {problem}")

    def _compile(self) -> None:
        """Pad every table to the same row count so evaluation is one array operation."""
        width = max(2, max(len(r) for r in self.tables.values()))
        xs = np.zeros((len(TABLE_NAMES), width))
        ys = np.zeros((len(TABLE_NAMES), width))
        last = np.zeros(len(TABLE_NAMES), dtype=int)
        for t, name in enumerate(TABLE_NAMES):
            rows = self.tables[name]
            if len(rows) == 0:
                points = [(0.0, 0.0), (1.0, 1.0)]
            elif len(rows) == 1:
                points = [(rows[0].performer, rows[0].character)]
                points.append((rows[0].performer + 1.0, rows[0].character + 1.0))
            else:
                points = [(r.performer, r.character) for r in rows]
            k = len(points)
            xs[t, :k] = [p[0] for p in points]
            ys[t, :k] = [p[1] for p in points]
            xs[t, k:] = np.inf  # never below a query, so padding is never selected
            last[t] = k - 1
        self._xs = xs
        self._ys = ys
        self._last = last
        self._columns = np.arange(len(TABLE_NAMES))
        self._x_last = xs[self._columns, last]
        self._y_last = ys[self._columns, last]
        self._slopes = (self._y_last - ys[:, 0]) / (self._x_last - xs[:, 0])
        # The same rows as Python floats for :meth:`evaluate_one` (a live frame).
        self._rows_as_floats = [
            (xs[t, : last[t] + 1].tolist(), ys[t, : last[t] + 1].tolist(), float(self._slopes[t]))
            for t in range(len(TABLE_NAMES))
        ]

    # ----------------------------------------------------------------------------------
    def evaluate(self, performer_values: np.ndarray) -> np.ndarray:
        """Character values (..., 5, 3) for performer values (..., 5, 3), normalised."""
        x = np.asarray(performer_values, dtype=float)
        flat = x.reshape((*x.shape[:-2], len(TABLE_NAMES)))
        above = np.sum(flat[..., None] > self._xs, axis=-1)
        upper = np.clip(above, 1, self._last)
        lower = upper - 1
        cols = self._columns
        x0, x1 = self._xs[cols, lower], self._xs[cols, upper]
        y0, y1 = self._ys[cols, lower], self._ys[cols, upper]
        inside = y0 + (flat - x0) * (y1 - y0) / (x1 - x0)
        below = self._ys[:, 0] + (flat - self._xs[:, 0]) * self._slopes
        above_end = self._y_last + (flat - self._x_last) * self._slopes
        out = np.where(flat < self._xs[:, 0], below, inside)
        out = np.where(flat > self._x_last, above_end, out)
        return out.reshape(x.shape)

    def evaluate_one(self, performer_values: list[float]) -> list[float]:
        """Float twin of :meth:`evaluate` for one frame: the 15 performer values in
        table order (``hand.L.x`` ...) to the 15 character values. The same interpolation
        and extrapolation, found by bisection (a live frame pays per numpy call)."""
        out = []
        for x, (xs, ys, slope) in zip(performer_values, self._rows_as_floats, strict=True):
            if x < xs[0]:
                out.append(ys[0] + (x - xs[0]) * slope)
            elif x > xs[-1]:
                out.append(ys[-1] + (x - xs[-1]) * slope)
            else:
                upper = min(max(bisect.bisect_left(xs, x), 1), len(xs) - 1)
                x0, x1, y0, y1 = xs[upper - 1], xs[upper], ys[upper - 1], ys[upper]
                out.append(y0 + (x - x0) * (y1 - y0) / (x1 - x0))
        return out

    def rows(self, table: str) -> list[Row]:
        if table not in self.tables:
            raise TableError(f"table {table!r}: unknown table")
        return list(self.tables[table])

    def with_row(self, table: str, row: Row) -> CorrespondenceTables:
        """A copy with ``row`` inserted in order (replacing a row of the same name), e.g.
        a row captured from the live performer."""
        rows = [r for r in self.rows(table) if r.name != row.name]
        rows.append(row)
        rows.sort(key=lambda r: r.performer)
        tables = dict(self.tables)
        tables[table] = rows
        return CorrespondenceTables(tables)

    # ----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "format": TABLES_FORMAT,
            "version": TABLES_VERSION,
            "tables": {
                name: [
                    {
                        "name": r.name,
                        "performer": float(r.performer),
                        "character": float(r.character),
                    }
                    for r in rows
                ]
                for name, rows in self.tables.items()
            },
        }

    @classmethod
    def from_dict(cls, data: dict) -> CorrespondenceTables:
        """Parse and validate; :class:`TableError` names the table, row and reason."""
        if not isinstance(data, dict) or data.get("format") != TABLES_FORMAT:
            raise TableError(f"correspondence tables: format must be {TABLES_FORMAT!r}")
        if data.get("version") != TABLES_VERSION:
            raise TableError(
                f"correspondence tables: version must be {TABLES_VERSION}, "
                f"got {data.get('version')!r}"
            )
        raw = data.get("tables")
        if not isinstance(raw, dict):
            raise TableError("correspondence tables: 'tables' must be an object of tables")
        tables = {}
        for name, rows in raw.items():
            if not isinstance(rows, list):
                raise TableError(f"table {name!r}: expected a list of rows")
            parsed = []
            for i, row in enumerate(rows):
                if not isinstance(row, dict) or not {"name", "performer", "character"} <= set(row):
                    raise TableError(
                        f"table {name!r} row {i}: expected an object with name, performer "
                        "and character"
                    )
                parsed.append(Row(row["name"], row["performer"], row["character"]))
            tables[name] = parsed
        return cls(tables)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> CorrespondenceTables:
        try:
            data = read_json_file(path, "correspondence tables file")
        except FileReadError as err:
            raise TableError(str(err)) from None
        try:
            return cls.from_dict(data)
        except TableError as err:
            raise TableError(f"{path}: {err}") from None


# --------------------------------------------------------------------------------------
# Default rows from the performer's calibration and the character's landmarks


@dataclass(frozen=True)
class BodyKeyPoints:
    """One body's key points in its reference pose, relative to each extremity's parent
    point (neck base for hands and head, waist for feet), metres. name -> (5, 3) with NaN
    where a point does not apply to an extremity."""

    points: dict[str, np.ndarray]


def key_points(
    frames: LimbFrames,
    palm_offsets: np.ndarray,
    landmarks_from_neck: dict[str, np.ndarray],
    thigh_shank: tuple[float, float],
) -> BodyKeyPoints:
    """The default rows' key points of one body.

    ``palm_offsets`` (2, 3): palm centre from the wrist in the reference pose;
    ``landmarks_from_neck``: landmark -> position relative to the neck base (reference
    pose); ``thigh_shank``: leg segment lengths (metres).
    """
    nan = np.full((5, 3), np.nan)
    pts: dict[str, np.ndarray] = {}
    down = np.array([0.0, 0.0, -1.0])
    directions = {
        "hanging": down,
        "spread": None,  # outward, per side
        "overhead": np.array([0.0, 0.0, 1.0]),
        "forward": np.array([0.0, -1.0, 0.0]),
    }
    for pose, direction in directions.items():
        p = nan.copy()
        for i, sign in ((0, 1.0), (1, -1.0)):
            d = np.array([sign, 0.0, 0.0]) if direction is None else direction
            wrist = frames.roots[i] + frames.lengths[i] * d
            # The hand follows the arm (no wrist bend): turn the palm offset with it.
            p[i] = wrist + quat.rotate(quat.from_two_vectors(down, d), palm_offsets[i])
        pts[pose] = p
    # Hands together: both palms on the midline in front of the chest.
    if "LM-chest" in landmarks_from_neck:
        p = nan.copy()
        chest = landmarks_from_neck["LM-chest"]
        p[0] = p[1] = [0.0, chest[1] - 0.35 * frames.lengths[0], chest[2]]
        pts["hands_together"] = p
    for name, position in landmarks_from_neck.items():
        if name.startswith("LM-palm") or name.startswith("LM-sole"):
            continue
        p = nan.copy()
        p[0] = p[1] = position
        pts[name] = p
    # Feet, relative to the waist.
    thigh, shank = thigh_shank
    leg_poses = {
        "stand": (0.0, 0.0, -1.0),
        "forward": (0.0, -0.5, -0.866),
        "back": (0.0, 0.34, -0.94),
        "side": (0.42, 0.0, -0.906),
    }
    for pose, (x, y, z) in leg_poses.items():
        p = pts.setdefault(pose, nan.copy())
        for i, sign in ((2, 1.0), (3, -1.0)):
            p[i] = frames.roots[i] + frames.lengths[i] * np.array([sign * x, y, z])
    p = pts.setdefault("together", nan.copy())
    for i in (2, 3):
        p[i] = frames.roots[i] * np.array([0.3, 1.0, 1.0]) + [0.0, 0.0, -frames.lengths[i]]
    p = pts.setdefault("knee_up", nan.copy())
    for i in (2, 3):
        p[i] = frames.roots[i] + np.array([0.0, -thigh, -shank])
    # Head, relative to the neck base: the neck turned about X (nod) or Y (tilt).
    neck = frames.lengths[4] * np.array([0.0, 0.0, 1.0])
    head_poses = {
        "upright": None,
        "nod_forward": (np.array([1.0, 0.0, 0.0]), 0.5),
        "nod_back": (np.array([1.0, 0.0, 0.0]), -0.5),
        "tilt_left": (np.array([0.0, 1.0, 0.0]), -0.45),
        "tilt_right": (np.array([0.0, 1.0, 0.0]), 0.45),
    }
    for pose, turn in head_poses.items():
        p = pts.setdefault(pose, nan.copy())
        p[4] = neck if turn is None else quat.rotate(quat.from_axis_angle(*turn), neck)
    return BodyKeyPoints(pts)


_ROW_PRIORITY: Final = (
    "hanging",
    "spread",
    "overhead",
    "forward",
    "stand",
    "upright",
    "LM-face",
    "hands_together",
    "LM-chest",
    "LM-head_top",
    "LM-chin",
    "LM-shoulder.L",
    "LM-shoulder.R",
    "LM-hip.L",
    "LM-hip.R",
    "LM-knee.L",
    "LM-knee.R",
)


def default_tables(
    performer: BodyKeyPoints,
    character: BodyKeyPoints,
    performer_frames: LimbFrames,
    character_frames: LimbFrames,
    min_gap: float = MIN_ROW_GAP,
) -> CorrespondenceTables:
    """Rows for every table from the key points both bodies share.

    Each key point gives one row per axis: its normalised value on the performer and on
    the character. Rows are sorted; where two rows fall closer than ``min_gap`` in
    performer value, the more important one (the paper's key poses first) is kept.
    """
    names = [n for n in performer.points if n in character.points]
    order = {n: i for i, n in enumerate(_ROW_PRIORITY)}
    names.sort(key=lambda n: order.get(n, len(order)))
    perf = {n: performer_frames.normalise(performer.points[n]) for n in names}
    char = {n: character_frames.normalise(character.points[n]) for n in names}
    tables: dict[str, list[Row]] = {}
    for e, extremity in enumerate(EXTREMITIES):
        for a, axis in enumerate(AXES):
            table = f"{extremity}.{axis}"
            kept: list[Row] = []
            for n in names:
                x, y = perf[n][e, a], char[n][e, a]
                if not (np.isfinite(x) and np.isfinite(y)) or not _known_row_name(n, table):
                    continue
                if any(abs(x - r.performer) < min_gap for r in kept):
                    continue
                kept.append(Row(n, float(x), float(y)))
            kept.sort(key=lambda r: r.performer)
            tables[table] = kept
    return CorrespondenceTables(tables)
