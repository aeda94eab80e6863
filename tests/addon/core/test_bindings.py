"""Performer bindings and their preset file."""

from __future__ import annotations

import json

import pytest

from lucy_live.addon.core.bindings import (
    BindingError,
    PerformerBinding,
    bindings_from_dict,
    check_bindings,
    load_bindings,
    save_bindings,
)


def test_a_preset_saves_and_loads_the_bindings_in_performer_order(tmp_path):
    bindings = [PerformerBinding(1, "Ben"), PerformerBinding(0, "Lucy")]
    path = save_bindings(bindings, tmp_path / "presets" / "studio-a.json")
    assert json.loads(path.read_text())["format"] == "lucy-performer-bindings"
    assert load_bindings(path) == [PerformerBinding(0, "Lucy"), PerformerBinding(1, "Ben")]


def test_a_performer_or_a_rig_bound_twice_is_refused():
    with pytest.raises(BindingError, match="performer 0 is bound twice"):
        check_bindings([PerformerBinding(0, "Lucy"), PerformerBinding(0, "Ben")])
    with pytest.raises(BindingError, match="rig 'Lucy' is bound to performers 0 and 3"):
        check_bindings([PerformerBinding(0, "Lucy"), PerformerBinding(3, "Lucy")])


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([], "expected a JSON object"),
        ({"format": "lucy-bone-map", "version": 1, "bindings": []}, "field 'format'"),
        ({"format": "lucy-performer-bindings", "version": 9, "bindings": []}, "field 'version'"),
        ({"format": "lucy-performer-bindings", "version": 1, "bindings": {}}, "field 'bindings'"),
        (
            {
                "format": "lucy-performer-bindings",
                "version": 1,
                "bindings": [{"performer": 300, "rig": "A"}],
            },
            r"bindings\[0\]: performer 300: expected an id from 0 to 254",
        ),
        (
            {"format": "lucy-performer-bindings", "version": 1, "bindings": [{"performer": 1}]},
            r"bindings\[0\]: expected an object with performer and rig",
        ),
    ],
)
def test_a_preset_that_is_not_one_names_the_field(data, message):
    with pytest.raises(BindingError, match=message):
        bindings_from_dict(data, "studio-a.json")


def test_a_file_that_is_not_json_is_named(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{")
    with pytest.raises(BindingError, match=r"broken\.json: not JSON"):
        load_bindings(path)
    with pytest.raises(BindingError, match=r"missing\.json"):
        load_bindings(tmp_path / "missing.json")
