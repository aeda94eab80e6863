"""bench/data/mocap/clips.json: every committed real clip is there, whole, playable, honestly
described and split, and no held-out take is anywhere in it."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from lucy_live.bench import mocap_clips as mc
from lucy_live.bridge.performers import open_performer
from lucy_live.common.body import POINT_COUNT

MANIFEST = mc.load_manifest()
CLIPS = MANIFEST.clips
MAX_TOTAL_BYTES = 5_000_000


def _ids(clip: mc.Clip) -> str:
    return clip.path


@pytest.mark.parametrize("clip", CLIPS, ids=_ids)
def test_the_file_is_the_one_the_manifest_names(clip):
    assert clip.file.is_file(), f"{clip.path}: missing under {mc.DATA}"
    assert mc.sha256_of(clip.file) == clip.sha256, f"{clip.path}: sha256 differs from clips.json"
    assert clip.file.name == f"{clip.name}.bvh"
    assert clip.source["path"].endswith(f"/{clip.name}.bvh")
    assert clip.file.parent.name == f"cmu_{clip.conversion}"


@pytest.mark.parametrize("clip", CLIPS, ids=_ids)
def test_it_opens_through_the_bvh_performer_and_plays_sensor_samples(clip):
    performer = open_performer(f"bvh://{clip.file}?speed=max")
    assert performer.conversion == clip.conversion
    times = np.linspace(0.0, performer.duration_s, 5)
    samples = performer.sample(times)
    assert samples.positions.shape == (5, POINT_COUNT, 3)
    assert np.isfinite(samples.positions).all() and np.isfinite(samples.orientations).all()
    assert np.allclose(np.linalg.norm(samples.orientations, axis=-1), 1.0)
    # The waist moves between the first and last sample: motion, not a still pose.
    assert np.ptp(samples.positions[:, 0], axis=0).max() > 0.01


@pytest.mark.parametrize("clip", CLIPS, ids=_ids)
def test_every_range_is_inside_the_played_rows(clip):
    performer = mc.open_clip(clip)
    rows = performer.clip.motion.shape[0]
    ranges = [e.rows for e in clip.episodes]
    if clip.steady_rows is not None:
        ranges.append(clip.steady_rows)
    for first, last in ranges:
        dropped = rows - performer.frames
        assert dropped <= first <= last < rows, f"{clip.path}: rows {first}..{last} of {rows}"
        assert len(mc.frames_of(performer, (first, last))) == last - first + 1


@pytest.mark.parametrize("clip", [c for c in CLIPS if c.steady_rows], ids=_ids)
def test_walking_speeds_are_what_the_root_travels(clip):
    performer = mc.open_clip(clip)
    speed = mc.walk_speed(performer, clip.steady_rows)
    assert speed == pytest.approx(clip.speed_m_s, abs=0.005), clip.path
    (walk,) = [k for k in clip.kinds if k in mc.WALK_KINDS]
    low, high = mc.SPEED_CLASSES[walk]
    assert low <= speed < high, f"{clip.path}: {speed:.2f} m/s is not a {walk} ({low}-{high})"


@pytest.mark.parametrize("clip", [c for c in CLIPS if c.episodes], ids=_ids)
def test_contact_episodes_are_the_performers_own(clip):
    performer = mc.open_clip(clip)
    for episode in clip.episodes:
        assert episode.kind in clip.kinds
        distance = mc.joint_distance(performer, episode.joints, episode.rows)
        limit = mc.contact_limit(performer, episode.kind)
        if episode.kind == "sitting":
            measured, held = distance.max(), distance > limit
        else:
            measured, held = distance.min(), distance < limit
        assert measured == pytest.approx(episode.measured_m, abs=0.0005), (clip.path, episode)
        # The whole episode is contact at its two ends, and mostly in between.
        assert held[0] and held[-1] and held.mean() > 0.8, (clip.path, episode)


def test_every_kind_of_a_contact_clip_has_an_episode():
    for clip in CLIPS:
        for kind in clip.kinds:
            if kind in mc.CONTACT_KINDS:
                assert any(e.kind == kind for e in clip.episodes), f"{clip.path}: no {kind}"


def test_no_held_out_take_is_anywhere_in_the_data():
    names = set(mc.HELD_OUT)
    assert set(json.loads(mc.MANIFEST.read_text())["held_out"]) == names
    pattern = re.compile(r"(?<![0-9])(" + "|".join(sorted(names)) + r")(?![0-9])")
    for path in mc.DATA.rglob("*"):
        assert not pattern.search(path.name), f"held-out take in {path}"
    for clip in CLIPS:
        assert clip.name not in names and clip.subject != 5, clip.path
        assert not pattern.search(json.dumps(clip.source)), clip.path
        assert not (clip.subject == 131 and clip.trial != 1), clip.path
    # The manifest names them in its held-out list and nowhere else.
    rest = json.loads(mc.MANIFEST.read_text())
    del rest["held_out"]
    found = pattern.findall(json.dumps(rest))
    assert not found, f"clips.json names held-out takes outside 'held_out': {found}"


def test_the_data_is_small():
    total = sum(p.stat().st_size for p in mc.DATA.rglob("*") if p.is_file())
    assert total <= MAX_TOTAL_BYTES, f"bench/data/mocap holds {total} bytes"


def test_new_subjects_and_an_honest_split():
    subjects = {c.subject for c in CLIPS}
    others = subjects - {14, 131, 16}
    assert len(others) >= 4, f"subjects other than 14, 131 and 16: {sorted(others)}"
    for kind in mc.KINDS:
        tune = {c.subject for c in CLIPS if c.set == "tune" and kind in c.kinds}
        score = {c.subject for c in CLIPS if c.set == "score" and kind in c.kinds}
        if tune and score:
            assert any(t != s for t in tune for s in score), f"{kind}: tune and score one subject"


def _missing_from_score() -> list[str]:
    present = {k for c in CLIPS if c.set == "score" for k in c.kinds}
    return [kind for kind in mc.REQUIRED_IN_SCORE if kind not in present]


def test_the_kinds_missing_from_the_score_set_are_the_ones_declared_not_found():
    missing = _missing_from_score()
    assert sorted(missing) == sorted(MANIFEST.not_found), (
        f"score set lacks {missing}; clips.json declares not found {sorted(MANIFEST.not_found)}"
    )


@pytest.mark.xfail(strict=True, reason="clips.json not_found: no public clip found yet")
def test_the_score_set_holds_every_kind_issue_23_names():
    missing = _missing_from_score()
    assert not missing, f"the score set has no clip of: {', '.join(missing)}"


def test_a_malformed_manifest_names_the_clip_and_the_field(tmp_path):
    data = json.loads(mc.MANIFEST.read_text())
    bad = tmp_path / "clips.json"
    del data["clips"][2]["sha256"]
    bad.write_text(json.dumps(data))
    with pytest.raises(
        mc.ManifestError, match=r"clip 2 \(cmu_daz/08_08\.bvh\): missing field 'sha256'"
    ):
        mc.load_manifest(bad)
    data = json.loads(mc.MANIFEST.read_text())
    data["clips"][0]["set"] = "train"
    bad.write_text(json.dumps(data))
    with pytest.raises(mc.ManifestError, match=r"clip 0 .*set must be 'tune' or 'score'"):
        mc.load_manifest(bad)
    data = json.loads(mc.MANIFEST.read_text())
    data["clips"][0]["steady_rows"] = [9, 3]
    bad.write_text(json.dumps(data))
    with pytest.raises(mc.ManifestError, match=r"steady_rows: rows must be \[first, last\]"):
        mc.load_manifest(bad)
    bad.write_text("{}")
    with pytest.raises(mc.ManifestError, match="lucy-mocap-clips/1"):
        mc.load_manifest(bad)
