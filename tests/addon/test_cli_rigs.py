"""``lucy``'s rig options before Blender boots: the drive target's default is auto (the
rig's own IK controls where it has them, else FK), ``--armature`` names the rig, and the
bake check can be turned off (pure: only the argument parser runs)."""

from __future__ import annotations

import pytest

from lucy_live.addon import cli as lucy
from lucy_live.addon.core.methods import DriveTarget


def test_auto_is_the_first_drive_target():
    assert next(iter(DriveTarget)) is DriveTarget.AUTO
    assert DriveTarget("auto") == "auto"
    assert [t.value for t in DriveTarget] == ["auto", "ik", "fk"]


@pytest.mark.parametrize(
    "argv",
    [
        ["bake", "t.take", "--out", "o.blend"],
        ["live", "--source", "udp://127.0.0.1:47474"],
        ["render-node", "--source", "udp://127.0.0.1:47474"],
    ],
)
def test_every_command_that_drives_a_rig_defaults_to_auto_and_takes_an_armature(argv):
    parser = lucy.build_parser()
    args = parser.parse_args(argv)
    assert args.target == "auto"
    assert args.armature is None
    named = parser.parse_args([*argv, "--armature", "rig", "--target", "fk"])
    assert (named.armature, named.target) == ("rig", "fk")


def test_the_bake_check_is_on_unless_turned_off():
    parser = lucy.build_parser()
    assert parser.parse_args(["bake", "t.take", "--out", "o.blend"]).check is True
    assert parser.parse_args(["bake", "t.take", "--out", "o.blend", "--no-check"]).check is False


def test_an_unknown_target_is_one_line_naming_the_choices(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        lucy.main(["bake", "t.take", "--out", str(tmp_path / "o.blend"), "--target", "ikk"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "'auto', 'ik', 'fk'" in err
