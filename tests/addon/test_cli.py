"""``lucy`` refuses an output it cannot write before it boots Blender and does the work
(pure: the check runs before bpy is imported)."""

from __future__ import annotations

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
