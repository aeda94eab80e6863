"""The method and target enums keep today's strings (settings, JSON, CLI flags)."""

from __future__ import annotations

import json

import pytest

from lucy_live.addon.core.methods import DriveTarget, RetargetMethod, choices


def test_members_are_the_stored_strings():
    assert [m.value for m in RetargetMethod] == ["tables", "naive"]
    assert [t.value for t in DriveTarget] == ["auto", "ik", "fk"]
    assert RetargetMethod("naive") is RetargetMethod.NAIVE
    assert DriveTarget.FK == "fk" and f"{DriveTarget.IK}" == "ik"
    assert json.dumps({"method": RetargetMethod.TABLES}) == '{"method": "tables"}'


def test_an_unknown_string_is_refused():
    with pytest.raises(ValueError):
        DriveTarget("x")
    with pytest.raises(ValueError):
        RetargetMethod("ik")


def test_the_ik_fk_switch_follows_the_target():
    assert DriveTarget.IK.ik_fk_switch == 1.0
    assert DriveTarget.FK.ik_fk_switch == 0.0


def test_choices_lists_the_values_as_the_errors_do():
    assert choices(DriveTarget) == "'auto' or 'ik' or 'fk'"
    assert choices(RetargetMethod) == "'tables' or 'naive'"
