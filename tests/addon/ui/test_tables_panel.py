"""The correspondence-tables editor, headless: bpy.ops, the properties, a stub layout."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from ...ports import free_udp_port
from .stub_layout import draw

pytestmark = pytest.mark.blender

PERFORMER = "sim://calisthenics?height=1.70&seed=1"


@pytest.fixture(scope="module")
def profile_json(tmp_path_factory):
    path = tmp_path_factory.mktemp("profile") / "performer.json"
    subprocess.run(
        [sys.executable, "-m", "lucy_live.bridge", "profile", PERFORMER, "--out", str(path)],
        check=True,
        capture_output=True,
    )
    return path.read_text()


@pytest.fixture
def rig_with_tables(bpy, lucy_rig, profile_json):
    bpy.context.scene.lucy.live.profile_json = profile_json
    bpy.context.view_layer.objects.active = lucy_rig
    assert bpy.ops.lucy.tables_reset() == {"FINISHED"}
    return lucy_rig


def test_reset_gives_the_default_tables(bpy, rig_with_tables, ext_module):
    editor = ext_module("addon.blender.tables_editor")
    tables = editor.tables_from_armature(rig_with_tables)
    character = ext_module("addon.blender.character").character_from_armature(rig_with_tables)
    profile = ext_module("addon.core.profile").PerformerProfile.from_dict(
        json.loads(bpy.context.scene.lucy.live.profile_json)
    )
    defaults = ext_module("addon.core.retarget").default_tables_for(profile, character)
    # Blender keeps the values as single-precision floats: equal to seven digits.
    for name in defaults.tables:
        got, want = tables.rows(name), defaults.rows(name)
        assert [r.name for r in got] == [r.name for r in want], name
        for a, b in zip(got, want, strict=True):
            assert (a.performer, a.character) == pytest.approx((b.performer, b.character), abs=1e-6)
    assert len(rig_with_tables.data.lucy.tables) == 15


def test_rows_are_added_moved_removed_and_problems_named(bpy, rig_with_tables, ext_module):
    editor = ext_module("addon.blender.tables_editor")
    settings = rig_with_tables.data.lucy
    settings.table = "hand.L.x"
    before = len(settings.tables["hand.L.x"].rows)
    revision = settings.tables_revision
    assert bpy.ops.lucy.table_row_add(name="user:wide", performer=3.0, character=3.5) == {
        "FINISHED"
    }
    group = settings.tables["hand.L.x"]
    assert len(group.rows) == before + 1 and group.rows[group.row_index].name == "user:wide"
    assert settings.tables_revision > revision
    assert editor.problems(rig_with_tables, "hand.L.x") == [None] * (before + 1)
    # Moved above its neighbour, the row is out of performer order: its problem is named.
    assert bpy.ops.lucy.table_row_move(direction="UP") == {"FINISHED"}
    found = editor.problems(rig_with_tables, "hand.L.x")
    assert (
        found[group.row_index + 1] is not None
        and "strictly increasing" in found[group.row_index + 1]
    )
    with pytest.raises(ValueError, match=r"table 'hand\.L\.x' row \d+"):
        editor.tables_from_armature(rig_with_tables)
    labels = [e[1] for e in draw(bpy, "LUCY_PT_tables") if e[0] == "label"]
    assert any("strictly increasing" in text for text in labels), labels
    assert bpy.ops.lucy.table_row_remove() == {"FINISHED"}
    assert len(group.rows) == before
    # A typed value edit goes through the properties (and counts as an edit).
    revision = settings.tables_revision
    group.rows[0].character += 0.01
    assert settings.tables_revision == revision + 1


def test_presets_round_trip_and_a_bad_file_is_named(bpy, rig_with_tables, tmp_path, ext_module):
    editor = ext_module("addon.blender.tables_editor")
    path = tmp_path / "tables.json"
    assert bpy.ops.lucy.tables_save(filepath=str(path)) == {"FINISHED"}
    saved = editor.tables_from_armature(rig_with_tables).to_dict()
    rig_with_tables.data.lucy.tables.clear()
    assert bpy.ops.lucy.tables_load(filepath=str(path)) == {"FINISHED"}
    assert editor.tables_from_armature(rig_with_tables).to_dict() == saved
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "lucy-live.correspondence-tables", "version": 1, "tables": 3}')
    with pytest.raises(RuntimeError, match=r"bad\.json"):
        bpy.ops.lucy.tables_load(filepath=str(bad))


def test_the_panel_draws_rows_and_the_curve(bpy, rig_with_tables):
    rig_with_tables.data.lucy.table = "head.z"
    log = draw(bpy, "LUCY_PT_tables")
    assert ("template_list", "LUCY_UL_table_rows", "rows") in log
    assert ("template_curve_mapping", "mapping") in log
    node = bpy.data.node_groups[".Lucy table curve"].nodes["curve"]
    rows = rig_with_tables.data.lucy.tables["head.z"].rows
    points = [tuple(p.location) for p in node.mapping.curves[0].points]
    assert len(points) == max(len(rows), 2)
    assert points[0] == pytest.approx((rows[0].performer, rows[0].character), abs=1e-6)


def test_live_uses_an_edit_at_once_and_a_row_is_captured(
    bpy, rig_with_tables, tmp_path, ext_module
):
    live = ext_module("addon.blender.live_session")
    editor = ext_module("addon.blender.tables_editor")
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port()
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
    )
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "run",
            "--config",
            str(config),
            "--seconds",
            "6",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60
        while session.status.applied < 5 and time.monotonic() < deadline:
            live.timer_tick()
            time.sleep(1 / 60)
        rows = rig_with_tables.data.lucy.tables["hand.L.z"].rows
        rows[0].character -= 0.2  # an animator's edit
        live.timer_tick()
        assert session.tables.rows("hand.L.z")[0].character == pytest.approx(rows[0].character)
        rig_with_tables.data.lucy.table = "hand.L.z"
        labels = [e[1] for e in draw(bpy, "LUCY_PT_tables") if e[0] == "label"]
        assert any(text.startswith("Live: performer") for text in labels), labels
        result = bpy.ops.lucy.table_capture_row(
            "EXEC_DEFAULT", extremity="hand.L", landmark="LM-face", row_name="user:face"
        )
        assert result == {"FINISHED"}
        tables = editor.tables_from_armature(rig_with_tables)
        for axis in "xyz":
            assert "user:face" in [r.name for r in tables.rows(f"hand.L.{axis}")]
        live.timer_tick()
        assert "user:face" in [r.name for r in session.tables.rows("hand.L.x")]
    finally:
        live.stop_session()
        process.kill()
        process.communicate()


def test_rows_are_edited_only_after_the_defaults_are_made(bpy, lucy_rig, ext_module):
    """Before Reset the defaults (from the profile and the landmarks) are in use; an edit
    must not silently replace them by empty (identity) tables."""
    editor = ext_module("addon.blender.tables_editor")
    tables = ext_module("addon.core.tables")
    bpy.context.view_layer.objects.active = lucy_rig
    assert not editor.has_tables(lucy_rig)
    assert not bpy.ops.lucy.table_row_add.poll()
    with pytest.raises(tables.TableError, match="Reset to Defaults first"):
        editor.add_row(lucy_rig, "hand.L.x", tables.Row("user:a", 0.0, 0.0))
    assert len(lucy_rig.data.lucy.tables) == 0


def test_row_edits_are_undone_and_redone(bpy, rig_with_tables, ext_module):
    """The rows live in the armature's ID properties, so Blender's undo takes an edit back
    and the tables in use follow. Each row operator carries the UNDO flag; the bpy module
    runs no window manager, which is what pushes a step after such an operator, so the test
    pushes the step itself where Blender would."""
    editor = ext_module("addon.blender.tables_editor")
    for op in ("table_row_add", "table_row_remove", "table_row_move", "tables_reset"):
        assert "UNDO" in getattr(bpy.types, f"LUCY_OT_{op}").bl_options, op
    name = rig_with_tables.name
    rig_with_tables.data.lucy.table = "hand.L.x"

    def rows():  # re-resolved: an undo step reloads the data, old references die
        return [r.name for r in bpy.data.objects[name].data.lucy.tables["hand.L.x"].rows]

    def in_use():
        tables = editor.tables_from_armature(bpy.data.objects[name])
        return [row.name for row in tables.tables["hand.L.x"]]

    bpy.ops.ed.undo_push(message="before the edits")
    before = rows()
    assert bpy.ops.lucy.table_row_add(name="user:wide", performer=3.0, character=3.5) == {
        "FINISHED"
    }
    bpy.ops.ed.undo_push(message="Add Row")
    added = rows()
    assert "user:wide" in added and len(added) == len(before) + 1
    assert bpy.ops.lucy.table_row_remove() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Remove Row")
    assert rows() == before
    assert bpy.ops.ed.undo() == {"FINISHED"}
    assert rows() == added and "user:wide" in in_use(), "undo brings the removed row back"
    assert bpy.ops.ed.undo() == {"FINISHED"}
    assert rows() == before and "user:wide" not in in_use(), "and then takes the added one"
    assert bpy.ops.ed.redo() == {"FINISHED"}
    assert rows() == added
