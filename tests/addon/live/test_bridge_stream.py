"""The real bridge, as a subprocess, streaming into the receiver on loopback: every frame
arrives and is counted, the receiver's recording equals the bridge's own recording of the
same run datagram for datagram, a live sample is aligned in time, and replays of a take
arrive with their recorded sequence numbers (a second replay is a new stream)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from lucy_live.addon import take_io
from lucy_live.addon.live import POINT_OK, LinkStats, LiveReceiver, LiveSample
from lucy_live.common import take

from .helpers import finish_bridge, start_bridge, studio_config, wait_for

RUN_SECONDS = 3.0


@dataclass
class BridgeRun:
    stats: LinkStats
    live_take: Path
    bridge_take: Path
    mid_run: LiveSample
    mid_run_stats: LinkStats


@pytest.fixture(scope="module")
def bridge_run(tmp_path_factory) -> BridgeRun:
    """One real-time run of the bridge (virtual performer and camera, ``speed=1``) into a
    receiver that records it while the bridge records its own take."""
    tmp_path = tmp_path_factory.mktemp("bridge-run")
    live_take = tmp_path / "live.take"
    bridge_take = tmp_path / "bridge.take"
    with LiveReceiver(0) as receiver:
        receiver.start_recording(live_take)
        config = studio_config(tmp_path, receiver.port)
        process = start_bridge(
            "run",
            "--config",
            str(config),
            "--seconds",
            str(RUN_SECONDS),
            "--record",
            str(bridge_take),
        )
        try:
            wait_for(lambda: receiver.stats().ring_span_s >= 0.5, "half a second of frames")
            mid_run = receiver.sample_now(body_delay_s=0.25, camera_delay_s=0.3)
            mid_run_stats = receiver.stats()
        finally:
            finish_bridge(process)
        frames = len(take.load(bridge_take).frames)
        wait_for(lambda: receiver.stats().in_order >= frames, f"all {frames} frames")
        summary = receiver.stop_recording()
        assert summary.frames == frames and summary.errors == 0
        stats = receiver.stats()
    return BridgeRun(stats, live_take, bridge_take, mid_run, mid_run_stats)


def test_every_frame_of_the_bridge_arrives_and_is_counted(bridge_run):
    bridge = take.load(bridge_run.bridge_take)
    stats = bridge_run.stats
    assert len(bridge.frames) >= 60 * RUN_SECONDS * 0.9  # the performer's 60 Hz
    assert stats.received == stats.in_order == len(bridge.frames)
    assert stats.lost == stats.late == stats.repeated == stats.malformed == 0
    assert stats.newest_sequence == bridge.frames[-1].sequence
    assert stats.internal_errors == 0 and stats.receive_buffer_bytes > 0


def test_the_receivers_take_equals_the_bridges_own(bridge_run):
    live = take.load(bridge_run.live_take)
    bridge = take.load(bridge_run.bridge_take)
    assert [f.sequence for f in live.frames] == [f.sequence for f in bridge.frames]
    assert live.datagrams == bridge.datagrams  # byte for byte as published
    assert live.report.truncated_bytes == live.report.corrupt_records == 0
    for key in ("point_names", "wire_version", "format", "version"):
        assert live.header[key] == bridge.header[key]
    baked = take_io.load_take(bridge_run.live_take)
    reference = take_io.load_take(bridge_run.bridge_take)
    np.testing.assert_array_equal(baked.positions, reference.positions)
    np.testing.assert_array_equal(baked.camera, reference.camera)


def test_a_live_sample_is_bracketed_and_uses_one_clock(bridge_run):
    sample = bridge_run.mid_run
    assert sample is not None and not sample.clamped
    assert sample.after_sequence == sample.before_sequence + 1  # nothing lost on loopback
    assert sample.valid.all() and not sample.held.any()
    assert np.isfinite(sample.positions).all()
    np.testing.assert_allclose(np.linalg.norm(sample.orientations, axis=1), 1.0, atol=1e-6)
    assert sample.strain_valid and sample.strain.shape == (9,)
    camera = sample.camera
    assert camera is not None and camera.valid
    assert camera.pose_time_ns == camera.lens_time_ns == sample.capture_time_ns - 50_000_000
    sensors = sample.to_sensor_samples()
    assert sensors.positions.shape == (1, 7, 3) and sensors.valid.all()
    stats = bridge_run.mid_run_stats
    # One machine, one monotonic clock: a frame arrives after it was sent, and the bridge
    # sends after it captured (a real-time source stamps its reads).
    assert stats.transit_median_ms > 0 and stats.transit_p95_ms >= stats.transit_median_ms
    assert stats.build_median_ms >= 0
    assert stats.point_status == (POINT_OK,) * 7 and stats.camera_status == POINT_OK
    assert stats.frames_per_s > 0


def test_replays_keep_their_sequence_numbers_and_a_second_one_is_a_new_stream(tmp_path):
    recorded = tmp_path / "short.take"
    # A short take recorded as fast as possible, without sending a datagram.
    config = studio_config(tmp_path, 9, speed="max")  # port 9 (discard): nothing is sent
    finish_bridge(
        start_bridge(
            "record",
            "--config",
            str(config),
            "--quiet-network",
            "--seconds",
            "0.5",
            "--out",
            str(recorded),
        )
    )
    frames = take.load(recorded).frames
    with LiveReceiver(0) as receiver:
        for replay in (1, 2):
            finish_bridge(start_bridge("replay", str(recorded), "--port", str(receiver.port)))
            wait_for(
                lambda replay=replay: receiver.stats().in_order >= replay * len(frames),
                f"replay {replay}",
            )
            stats = receiver.stats()
            assert stats.newest_sequence == frames[-1].sequence
        assert stats.restarts == 1 and stats.in_order == 2 * len(frames)
        assert stats.lost == stats.late == stats.repeated == stats.malformed == 0
        newest = receiver.newest()
        np.testing.assert_allclose(newest.positions, frames[-1].positions)
