"""Interpolation between two frames and the bounded ring that serves it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lucy_live.addon.live.sample import FrameRing, interpolate_frames
from lucy_live.common import rotation_arrays as quaternions
from lucy_live.common import wire
from lucy_live.common.body import POINT_COUNT, SensorSamples
from lucy_live.common.timecode import Rate, Timecode

from .helpers import make_frame


def about_z(degrees: float) -> np.ndarray:
    half = math.radians(degrees) / 2
    return np.array([math.cos(half), 0.0, 0.0, math.sin(half)])


def pair():
    a = make_frame(10, 1_000_000_000, x=0.0)
    b = make_frame(11, 1_010_000_000, x=1.0)
    return a, b


def test_midpoint_positions_strain_camera_are_linear_and_orientations_slerp():
    a, b = pair()
    a.orientations[:] = about_z(0.0)
    b.orientations[:] = about_z(90.0)
    b.strain[:] = 1.0
    b.camera = wire.CameraState(
        camera_id=1, pan=30.0, tilt=10.0, roll=-2.0, position=(1.0, 2.0, 3.0), zoom=3000, focus=2500
    )
    a.camera = wire.CameraState(
        camera_id=1, pan=10.0, tilt=0.0, roll=2.0, position=(0.0, 0.0, 1.0), zoom=1000, focus=2000
    )
    sample = interpolate_frames(a, b, 0.5, 1_005_000_000)
    np.testing.assert_allclose(sample.positions[:, 0], 0.5)
    np.testing.assert_allclose(sample.positions[:, 1], np.arange(POINT_COUNT))
    # Halfway between 0 and 90 degrees about Z is 45 degrees about Z. (At the midpoint
    # slerp and a normalised average agree, so a quarter of the way is checked too.)
    np.testing.assert_allclose(
        sample.orientations, np.tile(about_z(45.0), (POINT_COUNT, 1)), atol=1e-12
    )
    quarter = interpolate_frames(a, b, 0.25, 1_002_500_000)
    np.testing.assert_allclose(quarter.orientations[0], about_z(22.5), atol=1e-12)
    np.testing.assert_allclose(sample.strain, 0.75, atol=1e-7)
    assert sample.strain_valid
    camera = sample.camera
    assert (camera.pan, camera.tilt, camera.roll) == pytest.approx((20.0, 5.0, 0.0))
    assert camera.position == pytest.approx((0.5, 1.0, 2.0))
    assert (camera.zoom, camera.focus) == pytest.approx((2000.0, 2250.0))
    assert camera.to_camera_state().zoom == 2000
    assert sample.valid.all() and not sample.held.any() and not sample.clamped
    assert (sample.before_sequence, sample.after_sequence, sample.fraction) == (10, 11, 0.5)


def test_slerp_keeps_the_hemisphere():
    """q and -q are one rotation: a sign flip between frames must not swing through 180."""
    a, b = pair()
    a.orientations[:] = about_z(10.0)
    b.orientations[:] = -about_z(30.0)
    sample = interpolate_frames(a, b, 0.5, 1_005_000_000)
    angle = np.degrees(quaternions.angle_between(sample.orientations[0], about_z(20.0)))
    assert angle == pytest.approx(0.0, abs=1e-6)


def test_pan_crossing_180_degrees_takes_the_short_way():
    a, b = pair()
    a.camera = wire.CameraState(pan=179.0)
    b.camera = wire.CameraState(pan=-179.0)
    assert interpolate_frames(a, b, 0.5, 0).camera.pan % 360.0 == pytest.approx(180.0)


def test_a_point_valid_in_one_bracket_holds_that_value_and_says_so():
    a, b = pair()
    a.status[2] = wire.STATUS_LOST  # head lost before, fine after
    b.status[3] = wire.STATUS_STALE  # hand.L fine before, stale after
    a.status[4] = b.status[4] = wire.STATUS_LOST  # hand.R lost in both
    b.positions[4] = (9.0, 9.0, 9.0)
    sample = interpolate_frames(a, b, 0.25, 0)
    assert sample.positions[2, 0] == 1.0 and sample.held[2] and sample.valid[2]
    assert sample.positions[3, 0] == 0.0 and sample.held[3] and sample.valid[3]
    assert not sample.valid[4] and not sample.held[4]
    assert sample.status[4] == wire.STATUS_LOST
    assert sample.positions[4, 0] == 0.0  # the nearer frame (a, at 0.25)
    assert sample.positions[0, 0] == 0.25 and not sample.held[0]
    assert sample.to_sensor_samples().valid[0].tolist() == [True] * 4 + [False, True, True]


def test_strain_and_camera_from_the_valid_bracket_only():
    a, b = pair()
    a.strain_status = wire.STATUS_LOST
    b.strain[:] = 0.9
    b.camera = None
    sample = interpolate_frames(a, b, 0.5, 0)
    np.testing.assert_allclose(sample.strain, 0.9, atol=1e-7)
    assert sample.camera.pan == 0.0 and sample.camera.zoom == 1000.0  # a's, held


def test_to_sensor_samples_is_one_frame_in_seconds():
    a, b = pair()
    samples = interpolate_frames(a, b, 0.5, 1_005_000_000).to_sensor_samples()
    assert isinstance(samples, SensorSamples) and len(samples) == 1
    assert samples.times_s[0] == pytest.approx(1.005)
    assert samples.positions.shape == (1, POINT_COUNT, 3)
    assert samples.strain.shape == (1, 9)


def test_ring_brackets_clamps_and_never_extrapolates():
    ring = FrameRing(capacity=100, horizon_s=10.0)
    assert ring.bracket(0) is None
    for k in (0, 1, 3):  # 2 missing
        ring.insert(k, make_frame(k, 1_000 + 10 * k, x=float(k)))
    before, after, fraction, clamped = ring.bracket(1_025)
    assert (before.sequence, after.sequence, fraction, clamped) == (1, 3, 0.75, False)
    frame, same, fraction, clamped = ring.bracket(1_010)
    assert frame is same and frame.sequence == 1 and not clamped
    assert ring.bracket(999)[0].sequence == 0 and ring.bracket(999)[3]
    last = ring.bracket(5_000)
    assert last[0] is last[1] and last[0].sequence == 3 and last[3]
    ring.insert(2, make_frame(2, 1_020, x=2.0))  # the late one goes where it belongs
    before, after, fraction, _ = ring.bracket(1_025)
    assert (before.sequence, after.sequence, fraction) == (2, 3, 0.5)
    assert interpolate_frames(before, after, fraction, 1_025).positions[0, 0] == 2.5
    # The frames captured after a time, oldest first; the late one in its place.
    assert [f.sequence for f in ring.captured_after(1_010)] == [2, 3]
    assert [f.sequence for f in ring.captured_after(None)] == [0, 1, 2, 3]
    assert ring.captured_after(1_030) == [] and len(ring.captured_after(0)) == 4


def test_ring_is_bounded_by_capacity_and_by_horizon():
    ring = FrameRing(capacity=50, horizon_s=1.0)
    for k in range(10_000):
        ring.insert(k, make_frame(k, k * 1_000_000))  # 1 ms apart: the capacity binds
    assert len(ring) == 50 and ring.oldest.sequence == 9_950 and ring.newest.sequence == 9_999
    ring = FrameRing(capacity=10_000, horizon_s=1.0)
    for k in range(5_000):
        ring.insert(k, make_frame(k, k * 10_000_000))  # 10 ms apart: the horizon binds
    assert len(ring) == 101 and ring.capture_span_ns() == 1_000_000_000
    ring.insert(5_000 - 200, make_frame(4_800, 4_800 * 10_000_000))  # far too old
    assert len(ring) == 101 and ring.oldest.sequence == 4_899


@pytest.mark.parametrize("seed", range(40))
def test_each_point_follows_the_bracket_rules_for_any_statuses(seed):
    """Every point of an interpolated frame, for random statuses in both brackets (the
    same frame twice included): valid in both is interpolated (positions exactly
    ``a + u (b - a)``, orientations slerped, the worse status); valid in one holds that
    one and says so; valid in neither takes the nearer frame and is invalid."""
    rng = np.random.default_rng(seed)
    statuses = [wire.STATUS_OK, wire.STATUS_WARNING, wire.STATUS_LOST, wire.STATUS_ABSENT]
    a = make_frame(10, 1_000_000_000, x=0.0)
    b = a if seed % 5 == 0 else make_frame(11, 1_010_000_000, x=1.0)
    for frame in {id(a): a, id(b): b}.values():
        frame.status[:] = rng.choice(statuses, POINT_COUNT)
        frame.positions[:] = rng.normal(size=(POINT_COUNT, 3))
        frame.orientations[:] = quaternions.normalise(rng.normal(size=(POINT_COUNT, 4)))
    u = float(rng.choice([0.0, 0.3, 0.5, 0.8, 1.0]))
    sample = interpolate_frames(a, b, u, 1_000_000_000 + round(u * 10_000_000))
    usable = wire.STATUS_WARNING
    for i in range(POINT_COUNT):
        a_ok, b_ok = a.status[i] <= usable, b.status[i] <= usable
        assert sample.valid[i] == (a_ok or b_ok)
        assert sample.held[i] == (a_ok != b_ok and a is not b)
        if a_ok and b_ok and a is not b:
            expected = a.positions[i] + u * (b.positions[i] - a.positions[i])
            assert np.array_equal(sample.positions[i], expected)
            slerped = quaternions.slerp(a.orientations[i], b.orientations[i], u)
            np.testing.assert_allclose(np.abs(slerped @ sample.orientations[i]), 1.0, atol=1e-12)
            assert sample.status[i] == max(a.status[i], b.status[i])
            continue
        source = b if (not a_ok and (b_ok or u >= 0.5)) else a
        assert np.array_equal(sample.positions[i], source.positions[i])
        assert np.array_equal(sample.orientations[i], source.orientations[i])
        assert sample.status[i] == source.status[i]
    assert sample.positions.dtype == float and sample.status.dtype == np.uint8


def test_studio_time_is_linear_and_timecode_and_performer_are_the_nearer_frames():
    a, b = pair()
    a.studio_time_ns, b.studio_time_ns = 1_798_000_000_000_000_000, 1_798_000_000_010_000_000
    a.timecode = Timecode.parse("01:00:00:00", Rate.FPS_25)
    b.timecode = a.timecode + 1
    a.performer = b.performer = 4
    early = interpolate_frames(a, b, 0.25, 1_002_500_000)
    assert early.studio_time_ns == 1_798_000_000_002_500_000
    assert str(early.timecode) == "01:00:00:00" and early.performer == 4
    late = interpolate_frames(a, b, 0.75, 1_007_500_000)
    assert late.studio_time_ns == 1_798_000_000_007_500_000
    assert str(late.timecode) == "01:00:00:01"
    held = interpolate_frames(b, b, 0.0, 1_010_000_000, clamped=True)
    assert held.studio_time_ns == b.studio_time_ns and held.timecode == b.timecode
    b.studio_time_ns = None  # one side without a studio time: no instant to give
    assert interpolate_frames(a, b, 0.5, 1_005_000_000).studio_time_ns is None


def test_v1_frames_sample_with_no_studio_time_no_timecode_performer_0():
    sample = interpolate_frames(*pair(), 0.5, 1_005_000_000)
    assert (sample.studio_time_ns, sample.timecode, sample.performer) == (None, None, 0)
