"""The emulator's pty link never replaces or removes anything it did not make."""

from __future__ import annotations

import os

import pytest

from lucy_live.bridge import cli
from lucy_live.bridge.emulators.pty_link import LinkError, PtyLink

MOTION = "sim://clap?speed=max"


def test_an_existing_file_at_the_link_path_is_refused_and_left_intact(tmp_path):
    path = tmp_path / "ttyUSB0"
    path.write_bytes(b"the user's data")
    with pytest.raises(LinkError, match="already exists and this emulator did not make it"):
        PtyLink(path)
    assert path.read_bytes() == b"the user's data"


def test_an_existing_symlink_is_refused_and_still_points_where_it_did(tmp_path):
    target = tmp_path / "real-device"
    target.write_bytes(b"")
    path = tmp_path / "port"
    path.symlink_to(target)
    with pytest.raises(LinkError):
        PtyLink(path)
    assert os.readlink(path) == str(target)


def _dead_pty() -> str:
    """The name of a pty that existed and is gone (its number free, not yet reused)."""
    master, slave = os.openpty()
    name = os.ttyname(slave)
    os.close(slave)
    os.close(master)
    if os.path.exists(name):  # pragma: no cover - a kernel that keeps closed ptys listed
        pytest.skip(f"{name} still listed after closing both ends")
    return name


def test_a_stale_link_to_a_pty_that_is_gone_is_replaced_and_said(tmp_path):
    # What an emulator killed with SIGKILL leaves behind: its link to a vanished pty.
    path = tmp_path / "flock"
    dead = _dead_pty()
    path.symlink_to(dead)
    link = PtyLink(path)
    try:
        assert link.replaced_stale == dead
        # the kernel likely gave the new pty the dead one's number: the link is live again
        assert os.path.exists(os.readlink(path)) and link.present
    finally:
        link.close()
    assert not os.path.lexists(path)


def test_a_link_to_a_live_pty_is_refused_even_when_another_program_made_it(tmp_path):
    master, slave = os.openpty()
    try:
        path = tmp_path / "flock"
        path.symlink_to(os.ttyname(slave))
        with pytest.raises(LinkError, match="already exists"):
            PtyLink(path)
        assert os.readlink(path) == os.ttyname(slave)
    finally:
        os.close(slave)
        os.close(master)


def test_a_dangling_link_to_something_not_a_pty_is_refused(tmp_path):
    path = tmp_path / "port"
    path.symlink_to(tmp_path / "unplugged-adapter")
    with pytest.raises(LinkError):
        PtyLink(path)
    assert os.readlink(path) == str(tmp_path / "unplugged-adapter")


def test_an_emulator_made_over_a_stale_link_says_it_replaced_it(tmp_path, capsys):
    # The path `emulate` and `run --emulate` both take (cli.make_emulator).
    path = tmp_path / "flock"
    path.symlink_to(_dead_pty())
    emulator = cli.make_emulator("flock", link=str(path), motion_url=MOTION)
    try:
        assert "stale link" in capsys.readouterr().err
        assert os.path.exists(os.readlink(path))
    finally:
        emulator.link.close()
    assert not os.path.lexists(path)


def test_a_file_next_to_the_link_is_never_touched(tmp_path):
    # The link used to be made as PATH.new and renamed over PATH: PATH.new was deleted.
    neighbour = tmp_path / "port.new"
    neighbour.write_bytes(b"keep me")
    link = PtyLink(tmp_path / "port")
    link.close()
    assert neighbour.read_bytes() == b"keep me"
    assert not (tmp_path / "port").exists()


def test_unplugging_removes_only_the_link_it_made(tmp_path):
    path = tmp_path / "port"
    link = PtyLink(path)
    path.unlink()
    path.write_bytes(b"put here by someone else")
    link.vanish()
    assert path.read_bytes() == b"put here by someone else"
    with pytest.raises(LinkError):
        link.appear()  # plugging back in would replace it: refused
    assert path.read_bytes() == b"put here by someone else"


def test_emulate_link_onto_a_file_exits_2_with_one_line_and_keeps_the_file(tmp_path, capsys):
    path = tmp_path / "notes.txt"
    path.write_text("precious\n")
    code = cli.main(["emulate", "fastrak", "--link", str(path), "--motion", MOTION])
    assert code == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and str(path) in error and "Traceback" not in error
    assert path.read_text() == "precious\n"


def test_run_emulate_with_a_config_naming_an_existing_port_touches_nothing(tmp_path, capsys):
    # A config that names a real port but still has an [emulate] table: the second
    # device's path exists. Nothing is replaced, and the first device's link (this
    # program's own) is removed again.
    real = tmp_path / "ttyUSB0"
    real.write_bytes(b"a device node stands for this")
    first = tmp_path / "adc"
    config = tmp_path / "studio.toml"
    config.write_text(
        f"""
[[device]]
name = "strain"
url = "adc://{first}?channels=9"
[device.emulate]
motion = "{MOTION}"

[[device]]
name = "glove"
url = "glove5dt://{real}"
strain = [4, 5, 6, 7, -1]
[device.emulate]
motion = "{MOTION}"
points = "hand.R"
"""
    )
    code = cli.main(["run", "--config", str(config), "--emulate", "--seconds", "1"])
    assert code == 2
    assert "ttyUSB0 already exists" in capsys.readouterr().err
    assert real.read_bytes() == b"a device node stands for this"
    assert not os.path.lexists(first)
