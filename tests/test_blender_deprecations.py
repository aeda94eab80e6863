"""The Blender-side runs' deprecation check (tests/blender_deprecations.py), on made-up
warnings: a new one fails with its text and origin, a known one passes, and Blender's
printed lines count as well as Python's warnings."""

from __future__ import annotations

import pytest

from . import blender_deprecations as deprecations


@pytest.fixture
def known_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(deprecations, "KNOWN_DIR", tmp_path)
    monkeypatch.delenv("LUCY_DEPRECATIONS", raising=False)
    return tmp_path


def _collected() -> deprecations.Collected:
    collected = deprecations.Collected()
    collected.warning(
        "DeprecationWarning",
        "'World.use_nodes' is expected to be removed in Blender 6.0",
        "tests/addon/blender/test_render_setup.py::test_key_world",
        "addon/blender/render_setup.py:46",
    )
    collected.warning("UserWarning", "not a deprecation", "t::u", "x.py:1")
    collected.printed(
        "Info: Saved\n00:01.250  rna | Warning: property 'Strip.x' at 0x7f3a12 is deprecated\n",
        "tests/addon/blender/test_bake.py::test_x",
        "stderr call",
    )
    return collected


def test_a_new_deprecation_fails_the_run_naming_it_and_where_it_came_from(known_dir):
    failed, lines = deprecations.judge(_collected(), (5, 3, 1), "5.3.1")
    text = "\n".join(lines)
    assert failed
    assert "NEW Blender 5.3.1 deprecation" in text and "5.3.txt" in text
    assert "'World.use_nodes' is expected to be removed in Blender 6.0" in text
    assert "test_render_setup.py::test_key_world (addon/blender/render_setup.py:46)" in text
    assert "Warning: property 'Strip.x' at 0x… is deprecated" in text  # address, time out
    assert "test_bake.py::test_x (captured stderr call)" in text
    assert "not a deprecation" not in text and "Info: Saved" not in text


def test_the_written_list_makes_the_same_run_pass_and_a_missing_one_is_reported(
    known_dir, monkeypatch
):
    monkeypatch.setenv("LUCY_DEPRECATIONS", "write")
    failed, lines = deprecations.judge(_collected(), (5, 3, 1), "5.3.1")
    assert not failed and "2 deprecation(s) written" in lines[0]
    assert len((known_dir / "5.3.txt").read_text().splitlines()) == 2 + 2  # header, two
    monkeypatch.delenv("LUCY_DEPRECATIONS")
    failed, lines = deprecations.judge(_collected(), (5, 3, 1), "5.3.1")
    assert not failed and lines == [
        "Blender 5.3.1: 2 deprecation warning(s) met, 2 known (5.3.txt)"
    ]
    failed, lines = deprecations.judge(deprecations.Collected(), (5, 3, 0), "5.3.0")
    assert not failed and len([line for line in lines if "listed, not seen" in line]) == 2
    # each version has its own list
    assert deprecations.judge(_collected(), (5, 0, 1), "5.0.1")[0]
