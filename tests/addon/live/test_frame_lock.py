"""Ticks counted against the studio frame clock."""

from __future__ import annotations

import pytest

from lucy_live.addon.live.frame_lock import MAX_CATCH_UP, FrameLock, GridEstimate
from lucy_live.common.timecode import FrameGrid, Rate, Timecode

ANCHOR_NS = 1_798_000_000_000_000_000


@pytest.mark.parametrize("rate", [Rate.FPS_25, Rate.FPS_29_97_DF, Rate.FPS_59_94_NDF], ids=str)
def test_one_tick_per_frame_at_the_target_phase_shows_every_frame(rate):
    grid = FrameGrid(rate, ANCHOR_NS, 0)
    lock = FrameLock()
    now = grid.start_ns(100) + round(0.25 * grid.frame_ns)
    for _ in range(1000):
        plan = lock.plan(grid, now)
        assert not plan.repeat and not plan.missed
        now += round(lock.seconds_to_next(grid, now) * 1e9)
    stats = lock.stats()
    assert (stats.shown, stats.repeated, stats.skipped) == (1000, 0, 0)
    assert stats.phase_p99_frames < 1e-6  # the timer woke exactly where it was asked
    assert stats.timecode == str(Timecode(1099, rate)) and stats.rate == rate.spelling


def test_repeats_and_skips_are_counted_and_missed_frames_planned():
    grid = FrameGrid(Rate.FPS_25, ANCHOR_NS, 0)
    lock = FrameLock()
    first = lock.plan(grid, grid.start_ns(10) + 1)
    assert first.restart and first.frame == 10
    assert lock.plan(grid, grid.start_ns(10) + 30_000_000).repeat  # again inside frame 10
    late = lock.plan(grid, grid.start_ns(13) + 5_000_000)  # 11 and 12 had no tick
    assert late.frame == 13 and late.missed == (11, 12)
    stall = lock.plan(grid, grid.start_ns(40))
    assert stall.missed == tuple(range(40 - MAX_CATCH_UP, 40))  # only the newest are solved
    back = lock.plan(grid, grid.start_ns(5))
    assert back.restart
    node = FrameLock(max_catch_up=100)  # a render node's: every missed frame solved
    node.plan(grid, grid.start_ns(10))
    assert node.plan(grid, grid.start_ns(60)).missed == tuple(range(11, 60))
    stats = lock.stats()
    assert (stats.shown, stats.repeated, stats.skipped, stats.restarts) == (4, 1, 2 + 26, 1)
    assert stats.phase_median_frames is not None


def test_the_timer_waits_for_the_next_frames_target_moment():
    grid = FrameGrid(Rate.FPS_25, ANCHOR_NS, 0)
    lock = FrameLock(target_phase=0.25)
    assert lock.seconds_to_next(grid, grid.start_ns(7)) == pytest.approx(0.050)
    assert lock.seconds_to_next(grid, grid.start_ns(7) + 30_000_000) == pytest.approx(0.020)
    with pytest.raises(ValueError, match="target_phase"):
        FrameLock(target_phase=1.0)


def test_the_grid_estimated_from_frames_is_the_latest_start_they_allow():
    rate = Rate.FPS_25
    truth = FrameGrid(rate, ANCHOR_NS + 7_000_000, 1000)
    estimate = GridEstimate()
    assert estimate.observe(None, None) is None
    for k in range(200):  # frames at 100 Hz, 3 ms after a 10 ms grid of their own
        studio = truth.anchor_ns + 3_000_000 + k * 10_000_000
        estimate.observe(studio, truth.timecode(truth.frame_at(studio)))
    grid = estimate.grid
    assert grid.anchor_frame == 1000
    assert 0 <= grid.anchor_ns - truth.anchor_ns <= 10_000_000
    assert grid.anchor_ns - truth.anchor_ns == 3_000_000  # the earliest frame in its frame


def test_a_frame_held_back_is_solved_on_the_next_tick_and_counted_skipped_once():
    grid = FrameGrid(Rate.FPS_25, ANCHOR_NS, 0)
    lock = FrameLock()
    lock.plan(grid, grid.start_ns(10))
    assert lock.plan(grid, grid.start_ns(11)).missed == ()
    lock.hold()  # frame 11's body frame had not arrived
    assert lock.plan(grid, grid.start_ns(12)).missed == (11,)
    lock.hold()  # nor 12's
    assert lock.held_in_a_row == 2
    plan = lock.plan(grid, grid.start_ns(13))
    assert plan.missed == (11, 12)
    lock.shown_on_time()
    stats = lock.stats()
    assert (stats.shown, stats.skipped, lock.held_in_a_row) == (2, 2, 0)
    with pytest.raises(ValueError, match="hold"):
        lock.plan(grid, grid.start_ns(13) + 1)  # a repeat
        lock.hold()
