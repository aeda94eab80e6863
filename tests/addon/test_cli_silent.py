"""``lucy`` refuses a run length or a hold that is not a finite number of seconds > 0,
in one line naming it, before Blender boots (pure: the check runs before bpy is
imported). ``lucy live --seconds nan`` used to return 0 having done nothing, and
``lucy calibrate --hold nan`` was accepted."""

from __future__ import annotations

import errno

import pytest

from lucy_live.addon import cli as lucy

BAD_SECONDS = ["nan", "-5", "0", "inf", "-inf", "ten"]


def _refused(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_:
        lucy.main(argv)
    assert exit_.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err  # one line: no usage block, no traceback
    assert captured.out == ""
    return lines[0]


@pytest.mark.parametrize("value", BAD_SECONDS)
def test_lucy_live_refuses_seconds_that_are_not_a_positive_finite_number(value, capsys):
    line = _refused(["live", "--source", "udp://127.0.0.1:47474", f"--seconds={value}"], capsys)
    assert line.startswith("lucy live: error: argument --seconds: ")
    assert value in line and "seconds > 0" in line


@pytest.mark.parametrize("value", BAD_SECONDS)
def test_lucy_calibrate_refuses_a_hold_that_is_not_a_positive_finite_number(
    value, tmp_path, capsys
):
    argv = ["calibrate", str(tmp_path / "c.take"), "--out", str(tmp_path / "p.json")]
    line = _refused([*argv, f"--hold={value}"], capsys)
    assert line.startswith("lucy calibrate: error: argument --hold: ")
    assert value in line and "seconds > 0" in line


@pytest.mark.parametrize("argv", [["render-node", "--source", "udp://127.0.0.1:47474"], ["nodes"]])
def test_the_other_listening_commands_refuse_nan_seconds_too(argv, capsys):
    line = _refused([*argv, "--seconds", "nan"], capsys)
    assert f"lucy {argv[0]}: error: argument --seconds: nan" in line


def test_a_usage_error_is_one_line_too(capsys):
    line = _refused(["live"], capsys)  # --source is required
    assert line == (
        "lucy live: error: the following arguments are required: --source (see lucy live --help)"
    )


@pytest.mark.parametrize(
    ("error", "line"),
    [
        (OSError(errno.ENOSPC, "No space left on device"), "No space left on device"),
        (
            OSError(errno.ENOSPC, "No space left on device", "/takes/a.take"),
            "/takes/a.take: No space left on device",
        ),
        (OSError("cannot receive frames on 127.0.0.1:1: busy"), "cannot receive frames on"),
        (OSError(), "OSError"),
    ],
)
def test_an_os_error_is_one_line_that_never_reads_none(error, line):
    text = lucy.os_error_text(error)
    assert text.startswith(line) and "None" not in text and not text.startswith(":")
