"""The OpenTimelineIO timeline of a session's takes (``lucy takes --otio``), read back with
``opentimelineio`` itself: clips at the takes' timecodes, gaps between them, at 25, 29.97
drop-frame and non-drop."""

from __future__ import annotations

import json
import random

import opentimelineio as otio
import pytest

from lucy_live.addon.take_list import read_take_info
from lucy_live.addon.timeline_export import TimelineError, build_timeline, write_timeline
from lucy_live.common.timecode import Rate, Timecode

from .takes import write_timed_take, write_v1_take


def _session(folder, rate: Rate, takes: list[tuple[str, int]], per_frame: int = 1):
    """Takes at ``rate``, each (start label, timecode frames), listed in a shuffled order."""
    paths = [
        write_timed_take(folder, f"s{i}", rate, start, count * per_frame, per_frame=per_frame)
        for i, (start, count) in enumerate(takes)
    ]
    random.Random(4).shuffle(paths)
    return [read_take_info(p) for p in paths]


def _written(infos, path):
    write_timeline(infos, path)
    return otio.adapters.read_from_file(str(path))


def _check_placed(timeline, rate: Rate, expected: list[tuple[str, int]], paths):
    """Every clip of the one track where its take's timecode says, read back from OTIO:
    its source start reads as the take's label, its duration its timecode frames, and its
    place on the track (global start + its range in the track) is that same timecode."""
    fps = float(rate.fps)
    (track,) = timeline.tracks
    clips = list(track.find_clips())
    assert len(clips) == len(expected)
    origin = timeline.global_start_time
    assert origin.rate == pytest.approx(fps)
    assert origin.to_timecode(fps, rate.drop_frame) == expected[0][0]
    for clip, (label, count), path in zip(clips, expected, paths, strict=True):
        start = clip.source_range.start_time
        assert start.to_timecode(fps, rate.drop_frame) == label
        assert start.value == Timecode.parse(label, rate).frame and start.rate == origin.rate
        assert clip.source_range.duration.value == count
        placed = origin + track.range_of_child(clip).start_time
        assert placed.value == start.value and placed.to_timecode(fps, rate.drop_frame) == label
        assert clip.media_reference.target_url == path.resolve().as_uri()
        assert clip.media_reference.available_range == clip.source_range
        assert clip.name == path.stem
        assert clip.metadata["lucy_live"]["timecode_start"] == label
    return track


def test_takes_at_25_become_clips_at_their_timecodes_with_gaps_between(tmp_path):
    expected = [("10:00:00:00", 50), ("10:00:10:00", 25), ("10:01:00:00", 100)]
    infos = _session(tmp_path, Rate.FPS_25, expected)
    timeline = _written(infos, tmp_path / "session.otio")
    paths = sorted((i.path for i in infos), key=lambda p: p.name)
    track = _check_placed(timeline, Rate.FPS_25, expected, paths)
    kinds = [type(item).__name__ for item in track]
    assert kinds == ["Clip", "Gap", "Clip", "Gap", "Clip"]
    # 10:00:02:00 to 10:00:10:00, 10:00:11:00 to 10:01:00:00 (frames)
    assert [item.duration().value for item in track][1::2] == [8 * 25, 49 * 25]
    assert track.duration().value == 60 * 25 + 100
    assert track.kind == otio.schema.TrackKind.Video
    assert timeline.metadata["lucy_live"] == {"timecode_rate": "25", "drop_frame": False}
    clip = track.find_clips()[0]
    assert clip.metadata["lucy_live"]["slate"] == "s0"
    assert clip.metadata["lucy_live"]["take"] == str(paths[0].resolve())


def test_drop_frame_clips_read_back_as_their_takes_timecode_labels(tmp_path):
    # 29.97 DF across a minute (;00 and ;01 of 00:01:00 do not exist), at a ten-minute
    # boundary (which drops none) and on the hour.
    expected = [("00:00:59;20", 12), ("00:09:59;29", 4), ("01:00:00;00", 30)]
    infos = _session(tmp_path, Rate.FPS_29_97_DF, expected, per_frame=4)
    path = tmp_path / "df.otio"
    timeline = _written(infos, path)
    paths = sorted((i.path for i in infos), key=lambda p: p.name)
    track = _check_placed(timeline, Rate.FPS_29_97_DF, expected, paths)
    # OTIO infers drop-frame labels at 29.97 without being told.
    for clip, (label, _) in zip(track.find_clips(), expected, strict=True):
        assert clip.source_range.start_time.to_timecode() == label
    # The first take's 12 frames from ;20 end at 00:01:00;03: the gap runs from ;04 to
    # 00:09:59;29, in frames (the labels skip 2 each minute but no frame is skipped).
    gap = track[1]
    assert isinstance(gap, otio.schema.Gap)
    first_end = Timecode.parse("00:00:59;20", Rate.FPS_29_97_DF) + 12
    assert str(first_end) == "00:01:00;04"
    assert gap.duration().value == Timecode.parse("00:09:59;29", Rate.FPS_29_97_DF) - first_end
    assert gap.duration().value == 17981 - 1802
    assert timeline.metadata["lucy_live"] == {"timecode_rate": "29.97df", "drop_frame": True}
    written = json.loads(path.read_text())
    assert written["global_start_time"]["rate"] == pytest.approx(30000 / 1001, abs=1e-12)


def test_a_non_drop_2997_session_reads_back_without_drop_frame(tmp_path):
    expected = [("00:59:56:12", 10), ("01:00:00:00", 10)]  # 00:59:56:12 NDF is frame 107892
    infos = _session(tmp_path, Rate.FPS_29_97_NDF, expected)
    timeline = _written(infos, tmp_path / "ndf.otio")
    paths = sorted((i.path for i in infos), key=lambda p: p.name)
    track = _check_placed(timeline, Rate.FPS_29_97_NDF, expected, paths)
    assert timeline.metadata["lucy_live"] == {"timecode_rate": "29.97ndf", "drop_frame": False}
    # Left to infer, OTIO would read the same frame as drop-frame: the metadata says not.
    assert track.find_clips()[0].source_range.start_time.to_timecode() == "01:00:00;00"


def test_overlapping_takes_go_on_a_second_track(tmp_path):
    # Two recorders of one performance, and a third take after both.
    infos = _session(
        tmp_path, Rate.FPS_24, [("10:00:00:00", 48), ("10:00:01:00", 48), ("10:00:05:00", 24)]
    )
    timeline = build_timeline(infos)
    first, second = timeline.tracks
    assert [c.name for c in first.find_clips()] == ["s0_10-00-00-00", "s2_10-00-05-00"]
    assert [type(item).__name__ for item in second] == ["Gap", "Clip"]
    assert second[0].duration().value == 24  # 10:00:00:00 to 10:00:01:00
    clip = second.find_clips()[0]
    placed = timeline.global_start_time + second.range_of_child(clip).start_time
    assert placed.to_timecode(24) == "10:00:01:00"
    assert (first.name, second.name) == ("Takes", "Takes 2")


def test_a_take_starting_where_the_last_ends_follows_it_with_no_gap(tmp_path):
    infos = _session(tmp_path, Rate.FPS_50, [("23:59:58:00", 50), ("23:59:59:00", 50)])
    (track,) = build_timeline(infos).tracks
    assert [type(item).__name__ for item in track] == ["Clip", "Clip"]
    assert track.duration().value == 100


def test_a_take_without_timecode_is_refused_by_name(tmp_path):
    good = read_take_info(write_timed_take(tmp_path, "a", Rate.FPS_25, "10:00:00:00", 5))
    old = read_take_info(write_v1_take(tmp_path / "old.take", 5))
    out = tmp_path / "t.otio"
    with pytest.raises(TimelineError, match="no timecode") as error:
        write_timeline([good, old], out)
    assert str(old.path) in str(error.value) and str(good.path) not in str(error.value)
    assert not out.exists()


def test_takes_at_two_rates_are_refused_naming_each_rates_takes(tmp_path):
    a = read_take_info(write_timed_take(tmp_path, "a", Rate.FPS_25, "10:00:00:00", 5))
    b = read_take_info(write_timed_take(tmp_path, "b", Rate.FPS_29_97_DF, "10:00:00;00", 5))
    out = tmp_path / "t.otio"
    with pytest.raises(TimelineError, match="2 timecode rates") as error:
        write_timeline([a, b], out)
    assert f"at 25: {a.path}" in str(error.value) and f"at 29.97df: {b.path}" in str(error.value)
    assert not out.exists()


def test_the_file_must_be_an_otio_and_there_must_be_takes(tmp_path):
    a = read_take_info(write_timed_take(tmp_path, "a", Rate.FPS_25, "10:00:00:00", 5))
    with pytest.raises(TimelineError, match=r"expected FILE\.otio"):
        write_timeline([a], tmp_path / "t.edl")
    with pytest.raises(TimelineError, match="no takes"):
        write_timeline([], tmp_path / "t.otio")
