"""``lucy`` refuses an output it cannot write before it boots Blender and does the work
(pure: the check runs before bpy is imported)."""

from __future__ import annotations

import pytest

from lucy_live.addon import cli as lucy


def test_the_add_on_command_checks_its_output_folder_before_the_work(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for argv in (
        ["bake", str(tmp_path / "t.take"), "--out", str(blocker / "sub" / "o.blend")],
        ["build-rig", "--out", str(blocker / "sub" / "lucy.blend")],
        ["render", str(tmp_path / "x.blend"), "--out", str(blocker / "frames")],
        ["render", str(tmp_path / "x.blend"), "--video", str(blocker / "v" / "demo.mp4")],
        ["live", "--source", "udp://127.0.0.1:47474", "--record", str(blocker / "t.take")],
        ["live", "--source", "udp://127.0.0.1:47474", "--summary", str(blocker / "s.json")],
    ):
        assert lucy.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "cannot create the folder" in err, err
        assert str(blocker) in err


def test_bind_pairs_a_performer_id_with_an_armature_name():
    assert lucy.parse_bind("1=Ben") == (1, "Ben")
    assert lucy.parse_bind("0=Lucy=2") == (0, "Lucy=2")  # the name is what follows the first =


@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (["--bind", "Ben"], "'Ben': expected PERFORMER=ARMATURE"),
        (["--bind", "x=Ben"], "'x=Ben': expected PERFORMER=ARMATURE"),
        (["--bind", "255=Ben"], "'255=Ben': expected PERFORMER=ARMATURE"),
        (["--bind", "1="], "'1=': expected PERFORMER=ARMATURE"),
        (["--performer", "-1"], "-1: expected a performer id 0..254"),
        (["--performer", "one"], "'one': expected a performer id 0..254"),
    ],
)
def test_bake_refuses_a_bad_performer_or_bind_before_blender_boots(tmp_path, capsys, argv, why):
    with pytest.raises(SystemExit) as exit_:
        lucy.main(["bake", str(tmp_path / "t.take"), "--out", str(tmp_path / "o.blend"), *argv])
    assert exit_.value.code == 2
    assert why in capsys.readouterr().err
