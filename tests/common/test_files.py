"""``common/files.py``: a file a user names is read only when it is a regular file within
its bound; a FIFO (which would block), a device (``/dev/zero`` never ends), a directory,
an oversized file, bytes that are not UTF-8 and JSON nested past the parser's stack are
each one ``FileReadError`` naming the file and the expected form. And the readers of
configs, profiles, tables, bone maps and bindings all go through it."""

from __future__ import annotations

import os
import threading

import pytest

from lucy_live.addon.core.bindings import BindingError, load_bindings
from lucy_live.addon.core.bone_map import BoneMap, BoneMapError
from lucy_live.addon.core.profile import PerformerProfile, ProfileError
from lucy_live.addon.core.tables import CorrespondenceTables, TableError
from lucy_live.bridge import config
from lucy_live.bridge.performers.bvh import BvhError, read_bvh
from lucy_live.common import files


def _fifo(path):
    os.mkfifo(path)
    return path


def _deep(path, depth=100_000):
    path.write_text("[" * depth + "]" * depth)
    return path


def test_a_fifo_is_refused_at_once_not_read(tmp_path):
    pipe = _fifo(tmp_path / "pipe")
    outcome = {}

    def read():
        try:
            files.read_text_file(pipe, "studio config")
        except files.FileReadError as error:
            outcome["error"] = str(error)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(5)
    assert not reader.is_alive(), "reading a FIFO blocked"
    assert outcome["error"] == f"{pipe}: is a FIFO, not a studio config; expected a regular file"


def test_a_device_a_folder_a_missing_file_and_an_oversized_one_are_named(tmp_path):
    with pytest.raises(files.FileReadError, match=r"^/dev/zero: is a character device"):
        files.read_regular_bytes("/dev/zero", "take file", 1 << 20)
    with pytest.raises(files.FileReadError, match="is a directory; expected a bone map"):
        files.read_json_file(tmp_path, "bone map")
    with pytest.raises(files.FileReadError, match=r"gone\.json: no such performer profile"):
        files.read_json_file(tmp_path / "gone.json", "performer profile")
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (files.MAX_TEXT_FILE_BYTES + 1))
    with pytest.raises(files.FileReadError, match=r"big\.json: 1048577 bytes; a lens preset may"):
        files.read_text_file(big, "lens preset")


def test_bytes_that_are_not_utf8_and_deep_or_broken_json_are_named(tmp_path):
    latin = tmp_path / "p.json"
    latin.write_bytes(b'{"name": "J\xf6rg"}')
    with pytest.raises(files.FileReadError, match=r"p\.json: byte 11 \(0xf6\) is not UTF-8"):
        files.read_json_file(latin, "performer profile")
    with pytest.raises(files.FileReadError, match="nested too deep to read"):
        files.read_json_file(_deep(tmp_path / "d.json"), "performer profile")
    broken = tmp_path / "b.json"
    broken.write_text('{"height": 1.7,,}')
    with pytest.raises(files.FileReadError, match=r"b\.json: not JSON \(line 1, column 16"):
        files.read_json_file(broken, "performer profile")


@pytest.mark.parametrize(
    ("load", "error"),
    [
        (PerformerProfile.load, ProfileError),
        (CorrespondenceTables.load, TableError),
        (BoneMap.load, BoneMapError),
        (load_bindings, BindingError),
        (config.load, config.ConfigError),
        (read_bvh, BvhError),
    ],
)
def test_every_reader_of_a_named_file_refuses_a_fifo_a_device_and_deep_json(load, error, tmp_path):
    for path in (_fifo(tmp_path / "pipe"), "/dev/zero", _deep(tmp_path / "deep")):
        with pytest.raises(error) as refused:
            load(path)
        assert str(path) in str(refused.value)
