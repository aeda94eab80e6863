"""tools/trim_bvh.py: the header kept byte for byte, the rows chosen, the two numbers."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from lucy_live.bridge.performers.bvh import parse_bvh
from lucy_live.tools.trim_bvh import TrimError, main, read_motion, trim_bvh

HEADER = (
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "  JOINT Head\n"
    "  {\n"
    "    OFFSET 0 5 0\n"
    "    CHANNELS 3 Zrotation Yrotation Xrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 2 0\n"
    "    }\n"
    "  }\n"
    "}\n"
    "MOTION\n"
)


def clip(rows: int = 10, frame_time: str = "0.00833333", newline: str = "\n") -> str:
    """A two-joint BVH whose row i holds the values i, i + 0.5, ... (so rows are told apart)."""
    body = [" ".join(f"{i + k / 10:.4f}" for k in range(9)) for i in range(rows)]
    text = HEADER + f"Frames:\t{rows}\n" + f"Frame Time:\t{frame_time}\n" + "\n".join(body) + "\n"
    return text.replace("\n", newline)


def test_header_is_kept_and_the_range_is_cut():
    text = clip()
    out = trim_bvh(text, 3, 6)
    assert out.startswith(HEADER)
    assert "Frames:\t4\n" in out and "Frame Time:\t0.00833333\n" in out
    motion = parse_bvh(out).motion
    assert motion.shape == (4, 9)
    np.testing.assert_allclose(motion[:, 0], [3, 4, 5, 6])


def test_step_resamples_and_doubles_the_frame_time_in_the_same_style():
    out = trim_bvh(clip(frame_time=".0083333"), 0, 9, step=2)
    assert "Frame Time:\t.0166666\n" in out
    np.testing.assert_allclose(parse_bvh(out).motion[:, 0], [0, 2, 4, 6, 8])
    assert parse_bvh(out).frame_time_s == pytest.approx(0.0166666)
    out = trim_bvh(clip(), 1, 8, step=3)
    assert "Frame Time:\t0.02499999\n" in out
    np.testing.assert_allclose(parse_bvh(out).motion[:, 0], [1, 4, 7])


def test_keep_first_keeps_the_t_pose_ahead_of_the_range():
    out = trim_bvh(clip(), 5, 9, step=2, keep_first=True)
    np.testing.assert_allclose(parse_bvh(out).motion[:, 0], [0, 5, 7, 9])
    assert "Frames:\t4\n" in out
    with pytest.raises(TrimError, match=r"rows 0\.\.4 .* rows 1\.\.9 .*starts at 1"):
        trim_bvh(clip(), 0, 4, keep_first=True)


def test_crlf_and_mixed_line_ends_are_kept_line_by_line():
    crlf = clip(newline="\r\n")
    out = trim_bvh(crlf, 2, 4)
    assert out.count("\r\n") == out.count("\n")  # every line still ends in CRLF
    assert out.startswith(HEADER.replace("\n", "\r\n"))
    mixed = HEADER.replace("\n", "\r\n") + "Frames: 3\nFrame Time: 0.01\n1 2 3 4 5 6 7 8 9\r\n"
    mixed += "2 2 3 4 5 6 7 8 9\n3 2 3 4 5 6 7 8 9"  # the last row without a line end
    out = trim_bvh(mixed, 1, 2)
    assert out == HEADER.replace("\n", "\r\n") + (
        "Frames: 2\nFrame Time: 0.01\n2 2 3 4 5 6 7 8 9\n3 2 3 4 5 6 7 8 9"
    )


def test_a_range_outside_the_rows_names_the_file_and_the_rows():
    with pytest.raises(TrimError, match=r"walk\.bvh: rows 8\.\.10 are not inside .* 0\.\.9"):
        trim_bvh(clip(), 8, 10, path="walk.bvh")
    with pytest.raises(TrimError, match=r"rows 5\.\.4"):
        trim_bvh(clip(), 5, 4)
    with pytest.raises(TrimError, match="step must be"):
        trim_bvh(clip(), 0, 4, step=0)


def test_malformed_files_name_the_line_and_the_expected_form():
    with pytest.raises(TrimError, match="no 'MOTION' line"):
        trim_bvh(HEADER.replace("MOTION\n", ""), 0, 0, path="x.bvh")
    with pytest.raises(TrimError, match=r"x\.bvh:17: 'Frames: 12' but the file has 10"):
        read_motion(clip().replace("Frames:\t10", "Frames:\t12"), "x.bvh")
    with pytest.raises(TrimError, match=r"x\.bvh:18: expected 'Frame Time: <number>'"):
        read_motion(clip().replace("Frame Time:\t0.00833333", "Frame Time: fast"), "x.bvh")
    with pytest.raises(TrimError, match="must be positive seconds"):
        read_motion(clip(frame_time="0"), "x.bvh")


def test_the_command_writes_the_cut_and_prints_both_checksums(tmp_path, capsys):
    source = tmp_path / "in.bvh"
    source.write_bytes(clip().encode())
    target = tmp_path / "out.bvh"
    assert main([str(source), str(target), "--first", "2", "--last", "7", "--step", "2"]) == 0
    printed = capsys.readouterr().out
    assert hashlib.sha256(source.read_bytes()).hexdigest() in printed
    assert hashlib.sha256(target.read_bytes()).hexdigest() in printed
    np.testing.assert_allclose(parse_bvh(target.read_text()).motion[:, 0], [2, 4, 6])
    assert main([str(source), str(tmp_path / "no.bvh"), "--first", "9", "--last", "12"]) == 2
    assert "not inside" in capsys.readouterr().err
    assert not (tmp_path / "no.bvh").exists()
