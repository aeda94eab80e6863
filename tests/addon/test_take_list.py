"""Takes listed (``lucy takes``' reading side): real take files, written with the
project's ``TakeWriter``, read back without Blender."""

from __future__ import annotations

from lucy_live.addon.take_list import (
    NO_TIMECODE,
    TakeInfo,
    TakeProblem,
    format_table,
    list_takes,
    read_take_info,
    slate_of,
    take_paths,
)
from lucy_live.common import take, wire
from lucy_live.common.timecode import Rate, Timecode

from .takes import timed_frame, write_timed_take, write_v1_take


def test_a_take_lists_its_slate_timecodes_frames_and_performers(tmp_path):
    path = write_timed_take(tmp_path, "scene4", Rate.FPS_25, "10:00:00:00", 50, performers=(0, 3))
    assert path.name == "scene4_10-00-00-00.take"
    info = read_take_info(path)
    assert info.slate == "scene4" and info.frames == 50 and info.untimed == 0
    assert (str(info.start), str(info.end), info.rate) == (
        "10:00:00:00",
        "10:00:01:24",
        Rate.FPS_25,
    )
    assert info.timecode_frames == 50 and info.start.frame == 900000
    assert info.duration_s == 49 / 25
    assert info.wire_versions == (2,) and info.performers == (0, 3)
    assert info.to_json() == {
        "file": str(path),
        "slate": "scene4",
        "timecode_start": "10:00:00:00",
        "timecode_end": "10:00:01:24",
        "timecode_rate": "25",
        "timecode_frames": 50,
        "frames": 50,
        "untimed_frames": 0,
        "duration_s": 1.96,
        "wire_versions": [2],
        "performers": [0, 3],
        "damage": None,
        "error": None,
    }


def test_frames_faster_than_the_timecode_span_fewer_timecode_frames(tmp_path):
    # The bridge at 119.88 Hz, the timecode at 29.97 DF: four frames to a timecode frame.
    path = write_timed_take(tmp_path, "fast", Rate.FPS_29_97_DF, "00:00:59;28", 20, per_frame=4)
    info = read_take_info(path)
    assert info.frames == 20 and info.timecode_frames == 5
    # Across the minute: ;28, ;29, then 00:01:00;02 to ;04 (;00 and ;01 are skipped labels).
    assert (str(info.start), str(info.end)) == ("00:00:59;28", "00:01:00;04")
    assert info.end - info.start == 4


def test_the_first_and_last_timecodes_are_in_capture_order(tmp_path):
    start = Timecode.parse("01:00:00:00", Rate.FPS_24)
    path = tmp_path / "late.take"
    with take.TakeWriter(path, {}) as writer:
        for k in (1, 0, 2, 4, 3):  # a datagram that arrived late, recorded after later ones
            writer.append_frame(wire.encode(timed_frame(k, start)))
    info = read_take_info(path)
    assert (str(info.start), str(info.end)) == ("01:00:00:00", "01:00:00:04")
    assert info.slate is None  # not named SLATE_HH-MM-SS-FF.take


def test_a_take_recorded_before_wire_v2_lists_no_timecode(tmp_path):
    info = read_take_info(write_v1_take(tmp_path / "old.take", 30))
    assert info.frames == 30 and info.start is None and info.end is None
    assert info.rate is None and info.timecode_frames == 0 and info.untimed == 30
    assert info.wire_versions == (1,) and info.performers is None
    assert info.duration_s == 29 * 16_666_667 / 1e9
    line = format_table([info]).splitlines()[1]
    assert NO_TIMECODE in line and " 30 " in line and "0.48 s" in line


def test_a_take_at_two_timecode_rates_is_a_problem_named(tmp_path):
    path = tmp_path / "two.take"
    with take.TakeWriter(path, {}) as writer:
        writer.append_frame(wire.encode(timed_frame(0, Timecode(0, Rate.FPS_25))))
        writer.append_frame(wire.encode(timed_frame(1, Timecode(0, Rate.FPS_30))))
    (problem,) = list_takes([path])
    assert isinstance(problem, TakeProblem)
    assert str(path) in problem.error and "at 25 and 30" in problem.error


def test_bad_files_are_named_and_the_rest_still_listed(tmp_path):
    good = write_timed_take(tmp_path, "a", Rate.FPS_25, "10:00:00:00", 10)
    junk = tmp_path / "junk.take"
    junk.write_bytes(b"NOTATAKE" + bytes(40))
    empty = tmp_path / "empty"
    empty.mkdir()
    missing = tmp_path / "missing.take"
    entries = list_takes([junk, good, missing, empty])
    assert [type(e) for e in entries] == [TakeProblem, TakeInfo, TakeProblem, TakeProblem]
    assert entries[1].path == good
    assert f"{junk}: bytes 0-7 are b'NOTATAKE'" in entries[0].error
    assert entries[2].error == f"{missing}: no such take file or folder"
    assert entries[3].error == f"{empty}: a folder with no .take files"
    assert entries[0].to_json() == {"file": str(junk), "error": entries[0].error}


def test_a_folder_lists_its_takes_in_name_order_not_its_subfolders(tmp_path):
    b = write_timed_take(tmp_path, "b", Rate.FPS_25, "09:00:00:00", 3)
    a = write_timed_take(tmp_path, "a", Rate.FPS_25, "11:00:00:00", 3)
    (tmp_path / "notes.txt").write_text("")
    (tmp_path / "older").mkdir()
    write_timed_take(tmp_path / "older", "c", Rate.FPS_25, "08:00:00:00", 3)
    assert take_paths([tmp_path]) == [a, b]


def test_a_torn_take_is_listed_with_its_damage(tmp_path):
    path = write_timed_take(tmp_path, "cut", Rate.FPS_50, "12:00:00:00", 10)
    path.write_bytes(path.read_bytes()[:-9])  # the recorder killed mid-record
    info = read_take_info(path)
    assert info.frames == 9 and str(info.end) == "12:00:00:08"
    assert "torn last record" in info.damage
    assert "torn last record" in format_table([info])


def test_the_slate_comes_from_the_bridges_take_name():
    assert slate_of("scene4_10-00-00-00.take") == "scene4"
    assert slate_of("scene_4_01-00-00-02_3.take") == "scene_4"  # the third take of a frame
    assert slate_of("clip.take") is None and slate_of("x_10-00-00.take") is None


def test_the_table_has_a_line_a_take_and_aligned_columns(tmp_path):
    infos = [
        read_take_info(write_timed_take(tmp_path, "a", Rate.FPS_59_94_DF, "10:00:00;00", 12)),
        read_take_info(write_v1_take(tmp_path / "v1.take", 5)),
    ]
    header, first, second = format_table(infos).splitlines()
    assert header.split()[:5] == ["file", "slate", "start", "end", "rate"]
    assert first.split()[1:5] == ["a", "10:00:00;00", "10:00:00;11", "59.94df"]
    assert first.index("10:00:00;00") == header.index("start") == second.index(NO_TIMECODE)
    assert first.index("12 ") == header.index("tc frames") + len("tc frames") - 2


def test_a_take_through_midnight_counts_on_into_the_next_day(tmp_path):
    info = read_take_info(write_timed_take(tmp_path, "late", Rate.FPS_25, "23:59:59:20", 10))
    assert (str(info.start), str(info.end)) == ("23:59:59:20", "00:00:00:04")
    assert info.end.frame < info.start.frame and info.timecode_frames == 10
