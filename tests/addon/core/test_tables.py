"""Correspondence tables: interpolation, linear extrapolation, validation, JSON, defaults."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.normalise import EXTREMITIES
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import default_tables_for
from lucy_live.addon.core.tables import TABLE_NAMES, CorrespondenceTables, Row, TableError
from lucy_live.bridge.performers import open_performer
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

HAND_X = [Row("LM-shoulder.R", -0.8, -0.6), Row("LM-face", -0.4, -0.3), Row("spread", 1.1, 1.0)]


def values_for(table: str, x: np.ndarray) -> np.ndarray:
    """A (N, 5, 3) query with ``x`` on one table and zeros elsewhere."""
    q = np.zeros((len(x), 5, 3))
    e, a = EXTREMITIES.index(table.rsplit(".", 1)[0]), "xyz".index(table[-1])
    q[:, e, a] = x
    return q, (e, a)


def test_interpolates_between_rows_and_extrapolates_linearly():
    tables = CorrespondenceTables({"hand.L.x": HAND_X})
    q, (e, a) = values_for("hand.L.x", np.array([-0.8, -0.6, -0.4, 0.35, 1.1, -1.2, 2.6]))
    out = tables.evaluate(q)[:, e, a]
    slope_high = (1.0 + 0.3) / (1.1 + 0.4)
    overall = (1.0 + 0.6) / (1.1 + 0.8)
    expected = [
        -0.6,
        -0.45,
        -0.3,
        -0.3 + 0.75 * slope_high,
        1.0,
        -0.6 - 0.4 * overall,  # below the first row: the table's overall slope
        1.0 + 1.5 * overall,  # beyond the last row: never clamped
    ]
    np.testing.assert_allclose(out, expected, atol=1e-12)
    # Other tables are empty: the identity.
    np.testing.assert_array_equal(np.delete(tables.evaluate(q).reshape(7, 15), e * 3 + a, 1), 0)


def test_one_row_shifts_and_empty_is_identity():
    tables = CorrespondenceTables({"head.z": [Row("upright", 1.0, 0.8)]})
    q, (e, a) = values_for("head.z", np.array([0.0, 1.0, 2.0]))
    np.testing.assert_allclose(tables.evaluate(q)[:, e, a], [-0.2, 0.8, 1.8])


@pytest.mark.parametrize(
    "rows, message",
    [
        (
            [Row("LM-face", 0.2, 0.1), Row("spread", 0.2, 1.0)],
            r"table 'hand.L.x' row 1 \('spread'\): performer values must be strictly increasing",
        ),
        (
            [Row("LM-face", float("nan"), 0.1)],
            r"table 'hand.L.x' row 0 \('LM-face'\): performer value must be a finite number",
        ),
        (
            [Row("LM-face", 0.1, float("inf"))],
            r"row 0 \('LM-face'\): character value must be a finite number",
        ),
        ([Row("LM-elbow", 0.1, 0.1)], r"table 'hand.L.x' row 0 \('LM-elbow'\): unknown landmark"),
        ([Row("knee_up", 0.1, 0.1)], r"row 0 \('knee_up'\): unknown landmark"),  # a foot pose
    ],
)
def test_invalid_tables_are_refused_naming_table_row_and_reason(rows, message):
    with pytest.raises(TableError, match=message):
        CorrespondenceTables({"hand.L.x": rows})


def test_unknown_table_name_is_refused():
    with pytest.raises(TableError, match=r"table 'hand\.X\.x': unknown table"):
        CorrespondenceTables({"hand.X.x": []})


def test_json_round_trip_and_errors(tmp_path):
    tables = CorrespondenceTables({"hand.L.x": HAND_X, "foot.R.y": [Row("user:lunge", 0.3, 0.5)]})
    path = tmp_path / "tables.json"
    tables.save(path)
    again = CorrespondenceTables.load(path)
    assert again.to_dict() == tables.to_dict()
    data = json.loads(path.read_text())
    data["tables"]["hand.L.x"][1]["performer"] = -0.9
    path.write_text(json.dumps(data))
    with pytest.raises(TableError, match=r"tables.json: table 'hand.L.x' row 1"):
        CorrespondenceTables.load(path)
    with pytest.raises(TableError, match="row 0: expected an object"):
        CorrespondenceTables.from_dict({**tables.to_dict(), "tables": {"hand.L.x": [[1, 2]]}})


def test_captured_row_is_inserted_in_order():
    tables = CorrespondenceTables({"hand.L.x": HAND_X})
    more = tables.with_row("hand.L.x", Row("user:mic", 0.5, 0.2))
    assert [r.name for r in more.rows("hand.L.x")] == [
        "LM-shoulder.R",
        "LM-face",
        "user:mic",
        "spread",
    ]
    replaced = more.with_row("hand.L.x", Row("user:mic", 0.6, 0.25))
    assert [r.performer for r in replaced.rows("hand.L.x")] == [-0.8, -0.4, 0.6, 1.1]


@pytest.fixture(scope="module")
def defaults():
    profile = PerformerProfile.from_dict(open_performer("sim://clap?height=1.8").calibration())
    return default_tables_for(profile, Character.from_layout(LUCY_LAYOUT))


def test_default_rows_cover_the_papers_key_poses(defaults):
    names = {r.name for t in TABLE_NAMES for r in defaults.rows(t)}
    for expected in ("spread", "hanging", "overhead", "LM-face", "LM-head_top", "hands_together"):
        assert expected in names
    # Rows closer than the minimum gap are merged (the chest sits on the face's midline
    # and at the hands-together height), so every table stays strictly increasing.
    hand_x = [r.name for r in defaults.rows("hand.L.x")]
    assert "LM-shoulder.R" in hand_x  # the opposite shoulder
    assert "LM-shoulder.L" in hand_x or "LM-hip.L" in hand_x  # own shoulder (or merged)
    for foot_pose in ("stand", "forward", "back", "side"):
        assert foot_pose in {
            r.name for t in ("foot.L.y", "foot.L.z", "foot.L.x") for r in defaults.rows(t)
        }
    assert all(len(defaults.rows(t)) >= 2 for t in TABLE_NAMES)


def test_default_rows_map_spread_and_hanging_on_lucy(defaults):
    # Arm spread out: sideways value about 1 on both bodies (palm a little beyond).
    spread = {r.name: r for r in defaults.rows("hand.L.x")}["spread"]
    assert spread.performer == pytest.approx(1.0, abs=0.2)
    assert spread.character == pytest.approx(1.0, abs=0.2)
    # The face: on the midline, so crossing (negative) on both, and Lucy's face row
    # differs from the performer's because her shoulders are narrower relative to arms.
    face = {r.name: r for r in defaults.rows("hand.L.x")}["LM-face"]
    assert face.performer < -0.2 and face.character < -0.2
    assert face.performer != pytest.approx(face.character, abs=0.03)


def test_flat_end_rows_do_not_clamp_a_reach():
    # Two landmarks that line up on the character (same value) at the low end.
    rows = [
        Row("LM-shoulder.R", -0.8, -0.56),
        Row("LM-hip.R", -0.7, -0.56),
        Row("spread", 1.1, 1.0),
    ]
    tables = CorrespondenceTables({"hand.L.x": rows})
    q, (e, a) = values_for("hand.L.x", np.array([-0.8, -2.0, -5.0]))
    out = tables.evaluate(q)[:, e, a]
    assert out[0] > out[1] > out[2]
