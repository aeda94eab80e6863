"""``lucy`` refuses an output it cannot write before it boots Blender and does the work
(pure: the check runs before bpy is imported)."""

from __future__ import annotations

import json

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


# -- lucy takes (no Blender: it boots none) --------------------------------------------------


def test_lucy_takes_lists_each_take_and_names_the_bad_ones(tmp_path, capsys):
    from lucy_live.common.timecode import Rate

    from .takes import write_timed_take, write_v1_take

    good = write_timed_take(tmp_path, "scene1", Rate.FPS_25, "10:00:00:00", 50)
    old = write_v1_take(tmp_path / "old.take", 20)
    bad = tmp_path / "bad.take"
    bad.write_bytes(b"LUCY")
    assert lucy.main(["takes", str(tmp_path), str(tmp_path / "gone.take")]) == 1
    out, err = capsys.readouterr()
    header, *lines = out.splitlines()
    assert header.split()[:3] == ["file", "slate", "start"]
    assert [line.split()[0] for line in lines] == [str(old), str(good)]
    assert lines[0].split()[1:4] == ["-", "no", "timecode"]
    assert lines[1].split()[1:6] == ["scene1", "10:00:00:00", "10:00:01:24", "25", "50"]
    assert err.splitlines() == [
        f"lucy takes: error: {bad}: 4 bytes is too short for a take file header",
        f"lucy takes: error: {tmp_path / 'gone.take'}: no such take file or folder",
    ]
    assert lucy.main(["takes", str(good), "--json"]) == 0
    (listed,) = json.loads(capsys.readouterr().out)
    assert listed["file"] == str(good) and listed["timecode_start"] == "10:00:00:00"


def test_lucy_takes_otio_writes_the_timeline_or_nothing(tmp_path, capsys):
    import opentimelineio as otio

    from lucy_live.common.timecode import Rate

    from .takes import write_timed_take, write_v1_take

    a = write_timed_take(tmp_path, "a", Rate.FPS_29_97_DF, "01:00:00;00", 30)
    b = write_timed_take(tmp_path, "b", Rate.FPS_29_97_DF, "01:00:10;00", 30)
    out = tmp_path / "edit" / "session.otio"
    assert lucy.main(["takes", str(b), str(a), "--otio", str(out)]) == 0
    assert f"wrote {out}: 2 clip(s) on 1 track(s) from 01:00:00;00 at 29.97df" in (
        capsys.readouterr().out
    )
    timeline = otio.adapters.read_from_file(str(out))
    clips = timeline.tracks[0].find_clips()
    assert [c.source_range.start_time.to_timecode() for c in clips] == [
        "01:00:00;00",
        "01:00:10;00",
    ]
    # A take without timecode, or a path that is not a take: the timeline is refused whole.
    old = write_v1_take(tmp_path / "old.take", 20)
    refused = tmp_path / "refused.otio"
    assert lucy.main(["takes", str(a), str(old), "--otio", str(refused)]) == 2
    err = capsys.readouterr().err
    assert f"--otio {refused} not written" in err and str(old) in err and "no timecode" in err
    assert lucy.main(["takes", str(a), str(tmp_path / "x.take"), "--otio", str(refused)]) == 2
    assert "not usable takes" in capsys.readouterr().err
    assert not refused.exists()


def test_the_lucy_command_gets_opentimelineio_wherever_the_project_installs_it():
    """``lucy`` is installed by ``pip install -e .`` (the project's dependencies) and, in
    the Blender 4.5 venv, with ``--no-deps`` beside a list of its own: both must bring
    opentimelineio, which ``lucy takes --otio`` imports; the extension does not bundle it."""
    import tomllib

    from ..conftest import REPO

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert "opentimelineio==0.18.1" in project["dependencies"]
    assert project["scripts"]["lucy"] == "lucy_live.addon.cli:main"
    makefile = (REPO / "Makefile").read_text()
    recipe = makefile.split("$(VENV45)/.installed: pyproject.toml")[1].split("\n\n")[0]
    assert '"opentimelineio==0.18.1"' in recipe and "--no-deps -e ." in recipe
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert not any("opentimelineio" in wheel for wheel in manifest["wheels"])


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
