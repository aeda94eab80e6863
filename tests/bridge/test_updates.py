"""Readers hand the bridge typed updates (bridge/updates.py); DeviceRunner.deliver applies
them in one loop. What each kind of reader yields, and what a runner makes of it."""

from __future__ import annotations

from lucy_live.bridge import config, registry
from lucy_live.bridge.devices import vmc
from lucy_live.bridge.runtime import Bridge
from lucy_live.bridge.samples import CameraRecord, TrackerRecord
from lucy_live.bridge.updates import (
    CameraUpdate,
    CycleEnd,
    PerformanceTime,
    PointUpdate,
)
from lucy_live.common import wire

from ..ports import free_udp_port


def test_a_tracker_yields_poses_in_its_transmitter_frame_and_ends_cycles_at_its_last_station():
    reader = registry.make_reader("fastrak:///dev/x?stations=1,2")
    records = [
        TrackerRecord(1, (0.1, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), " "),
        TrackerRecord(2, (0.2, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), "W"),
    ]
    updates = reader.updates(records, {"1": 0, "2": 1})
    assert [type(u) for u in updates] == [PointUpdate, PointUpdate, CycleEnd]
    assert updates[0].key == "1" and updates[0].in_transmitter_frame
    assert (updates[0].status, updates[1].status) == (wire.STATUS_OK, wire.STATUS_WARNING)


def test_vmc_works_out_bone_poses_only_when_a_bone_is_mapped():
    reader = registry.make_reader("vmc+udp://127.0.0.1:39539")
    packet = vmc.VmcPacket()
    packet.bones["Hips"] = ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))
    assert [type(u) for u in reader.updates([packet], {"waist": 0})] == [CycleEnd]
    mapped = reader.updates([packet], {"Hips": 0})
    assert mapped[0].key == "Hips" and not mapped[0].in_transmitter_frame


def test_a_camera_reader_yields_the_wire_camera_state():
    reader = registry.make_reader("freed+udp://127.0.0.1:40000")
    record = CameraRecord(3, 10.0, -2.0, 0.5, (1.0, 2.0, 1.5), 2000, 100, 7)
    (update, end) = reader.updates([record], {})
    assert isinstance(update, CameraUpdate) and isinstance(end, CycleEnd)
    assert (update.state.camera_id, update.state.zoom, update.state.user) == (3, 2000, 7)


def test_a_speed_max_performer_stamps_frames_with_its_own_clock():
    port = free_udp_port()
    studio = config.from_dict(
        {
            "output": {"port": port},
            "device": [{"name": "sim", "url": "sim://clap?speed=max"}],
        }
    )
    bridge = Bridge(studio, publish_live=False, status_port=free_udp_port())
    frames = []
    bridge.on_frame.append(frames.append)
    try:
        runner = bridge.runners[0]
        runner.reader.connect()
        records = runner.reader.read() + runner.reader.read()
        assert PerformanceTime in {type(u) for u in runner.reader.updates(records, {})}
        runner.deliver(records, arrival_ns=123)
        steps = [f.capture_time_ns - bridge.virtual_epoch_ns for f in frames]
        assert steps == [0, int(1e9 / runner.reader.motion.rate_hz)]  # as stamped: int(t * 1e9)
    finally:
        bridge.stop()
