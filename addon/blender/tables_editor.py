"""The correspondence tables as the animator edits them: on the armature, in Blender.

The fifteen tables live on the armature data (``Armature.lucy.tables``: one
:class:`~..ui.properties.LucyTable` per table, rows of name, performer value, character
value), so they are saved in the .blend, undoable, and belong to the character. Plain
functions here turn them into the core's :class:`~..core.tables.CorrespondenceTables`
and back, report each row's problem, capture a row from the live performer, reset to the
defaults, save and load presets (the core's JSON format), and keep the curve the panel
draws. The live session and the next bake read the tables through
:func:`tables_from_armature`, so an edit applies at once.
"""

from __future__ import annotations

import bpy
import numpy as np

from ..core.normalise import AXES
from ..core.tables import (
    TABLE_NAMES,
    CorrespondenceTables,
    Row,
    TableError,
    row_problems,
)

CURVE_GROUP = ".Lucy table curve"  # a hidden node group whose float curve the panel draws


def _settings(owner):
    """``Armature.lucy`` of an armature object, or of the armature data itself."""
    return owner.data.lucy if isinstance(owner, bpy.types.Object) else owner.lucy


def has_tables(arm_obj: bpy.types.Object) -> bool:
    """Whether the armature carries edited tables (else the defaults are used)."""
    return len(_settings(arm_obj).tables) > 0


def rows_of(arm_obj, table: str) -> list[Row]:
    group = _settings(arm_obj).tables.get(table)
    return [Row(r.name, r.performer, r.character) for r in group.rows] if group else []


def tables_from_armature(arm_obj: bpy.types.Object) -> CorrespondenceTables | None:
    """The edited tables, validated (``TableError`` names the table and row), or None
    when the armature has none (the solver then builds the defaults)."""
    if len(_settings(arm_obj).tables) == 0:
        return None
    return CorrespondenceTables({name: rows_of(arm_obj, name) for name in TABLE_NAMES})


def store_tables(arm_obj: bpy.types.Object, tables: CorrespondenceTables) -> None:
    """Write ``tables`` onto the armature (replacing what was there)."""
    settings = _settings(arm_obj)
    settings.tables.clear()
    for name in TABLE_NAMES:
        group = settings.tables.add()
        group.name = name
        for row in tables.rows(name):
            item = group.rows.add()
            item.name, item.performer, item.character = row.name, row.performer, row.character
    settings.tables_revision += 1
    refresh_curve(arm_obj.data)


def problems(arm_obj, table: str) -> list[str | None]:
    """Each row's problem in ``table`` (None where it is fine), for the row list; the
    armature object or its data."""
    return row_problems(table, rows_of(arm_obj, table))


def add_row(arm_obj: bpy.types.Object, table: str, row: Row) -> int:
    """Insert ``row`` in performer order (replacing a row of the same name); its index."""
    rows = [r for r in rows_of(arm_obj, table) if r.name != row.name]
    rows.append(row)
    rows.sort(key=lambda r: r.performer)
    _write_rows(arm_obj, table, rows)
    return rows.index(row)


def remove_row(arm_obj: bpy.types.Object, table: str, index: int) -> None:
    rows = rows_of(arm_obj, table)
    if not 0 <= index < len(rows):
        raise TableError(f"table {table!r}: no row {index} (it has {len(rows)})")
    del rows[index]
    _write_rows(arm_obj, table, rows)


def move_row(arm_obj: bpy.types.Object, table: str, index: int, step: int) -> int:
    """Move a row up (-1) or down (+1); the new index. (Rows must stay in performer order
    to validate: moving one out of order shows the problem on its row.)"""
    rows = rows_of(arm_obj, table)
    target = min(max(index + step, 0), len(rows) - 1)
    rows.insert(target, rows.pop(index))
    _write_rows(arm_obj, table, rows)
    return target


def _write_rows(arm_obj: bpy.types.Object, table: str, rows: list[Row]) -> None:
    settings = _settings(arm_obj)
    if len(settings.tables) == 0:
        # The defaults are in use (they need the profile and the character): Reset makes
        # them first.
        raise TableError(
            f"{arm_obj.name}: the default tables are in use; Reset to Defaults first, "
            "then edit their rows"
        )
    group = settings.tables[table]
    group.rows.clear()
    for row in rows:
        item = group.rows.add()
        item.name, item.performer, item.character = row.name, row.performer, row.character
    settings.tables_revision += 1
    refresh_curve(arm_obj.data)


def capture_rows(
    arm_obj: bpy.types.Object, retargeter, samples, extremity: str, landmark: str, name: str
) -> list[str]:
    """The performer holds a pose touching (or meaning) ``landmark``; a row named ``name``
    pairing the performer's current value with the character's landmark goes into the
    three tables of ``extremity`` (e.g. ``hand.L``). Returns the tables changed."""
    tables = tables_from_armature(arm_obj) or retargeter.tables
    retargeter.tables = tables
    changed = []
    for axis in AXES:
        table = f"{extremity}.{axis}"
        tables = retargeter.capture_row(samples, table, landmark, name)
        changed.append(table)
    store_tables(arm_obj, tables)
    return changed


def refresh_curve(armature: bpy.types.Armature) -> bpy.types.ShaderNode:
    """Put the selected table's rows (performer -> character) into the float-curve node
    the panel draws with ``template_curve_mapping``; the view spans the rows. Called when
    rows or the selection change (a panel's draw may not write data)."""
    settings = armature.lucy
    group_rows = settings.tables.get(settings.table)
    rows = [(r.performer, r.character) for r in group_rows.rows] if group_rows else []
    group = bpy.data.node_groups.get(CURVE_GROUP)
    if group is None:
        group = bpy.data.node_groups.new(CURVE_GROUP, "ShaderNodeTree")
    node = group.nodes.get("curve") or group.nodes.new("ShaderNodeFloatCurve")
    node.name = "curve"
    mapping = node.mapping
    points = sorted(rows) or [(0.0, 0.0), (1.0, 1.0)]
    if len(points) == 1:
        points.append((points[0][0] + 1.0, points[0][1] + 1.0))
    xs, ys = np.array(points).T
    mapping.use_clip = False
    pad = 0.1 * max(float(np.ptp(xs)), float(np.ptp(ys)), 0.1)
    mapping.clip_min_x, mapping.clip_max_x = float(xs.min() - pad), float(xs.max() + pad)
    mapping.clip_min_y, mapping.clip_max_y = float(ys.min() - pad), float(ys.max() + pad)
    curve = mapping.curves[0]
    while len(curve.points) > 2:
        curve.points.remove(curve.points[-1])
    curve.points[0].location = points[0]
    curve.points[1].location = points[-1]
    for x, y in points[1:-1]:
        curve.points.new(x, y)
    for point in curve.points:
        point.handle_type = "VECTOR"  # piecewise linear, as the table evaluates
    mapping.update()
    return node


def curve_for_panel() -> bpy.types.ShaderNode | None:
    """The node :func:`refresh_curve` filled, if any (read-only: for ``draw``)."""
    group = bpy.data.node_groups.get(CURVE_GROUP)
    return group.nodes.get("curve") if group is not None else None
