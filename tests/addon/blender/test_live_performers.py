"""Several performers on one live stream: each character follows its own performer's
frames; an id the cast does not know is counted, shown, never applied; a receiver whose
clock is far from the bridge's says so.

Frames are sent over real UDP as the bridge of several performers sends them (a frame
per performer per cycle, each with its own sequence number, the cycle's capture time,
studio time and timecode), here by the test itself so that the studio clock can be set
wrong on purpose.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from ...bridge_record import UNTIL_ENDED_S, stream_until
from ...humanoids import build_armature, humanoid

pytestmark = pytest.mark.blender

URLS = {0: "sim://calisthenics?height=1.62&seed=3", 1: "sim://clap?height=1.84&seed=5"}
OFFSET_X = {0: 0.0, 1: 3.0, 9: -50.0}  # where each performer stands: whose frame it is
STRAY = 9  # a performer id nobody bound or announced
RATE_HZ = 60


class Stream(threading.Thread):
    """Sends performers 0 and 1 (and every 10th cycle a stray id) at 60 Hz for
    ``seconds`` or until :attr:`ended` is set, stamping studio time ``skew_s`` off this
    machine's clock."""

    def __init__(self, ext_module, port: int, seconds: float, skew_s: float = 0.0) -> None:
        super().__init__(daemon=True)
        self.wire = ext_module("common.wire")
        self.timecode = ext_module("common.timecode")
        performers = ext_module("bridge.performers")
        self.played = {i: performers.open_performer(url) for i, url in URLS.items()}
        self.port, self.seconds, self.skew_ns = port, seconds, round(skew_s * 1e9)
        self.sent = {0: 0, 1: 0, STRAY: 0}
        self.ended = threading.Event()

    def profiles(self, ext_module) -> dict:
        profile = ext_module("addon.core.profile").PerformerProfile
        return {i: profile.from_dict(p.calibration()) for i, p in self.played.items()}

    def run(self) -> None:
        import socket

        wire, rate = self.wire, self.timecode.Rate.FPS_30
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        start, sequence, k = time.monotonic(), 0, 0
        while time.monotonic() - start < self.seconds and not self.ended.is_set():
            capture = time.monotonic_ns()
            studio = time.time_ns() + self.skew_ns
            cycle = [0, 1] + ([STRAY] if k % 10 == 0 else [])
            for performer in cycle:
                samples = self.played[performer if performer != STRAY else 0].sample(
                    np.array([k / RATE_HZ])
                )
                frame = wire.Frame(sequence=sequence, capture_time_ns=capture)
                frame.sent_time_ns = capture
                frame.positions[:] = np.nan_to_num(samples.positions[0])
                frame.positions[:, 0] += OFFSET_X[performer]
                frame.orientations[:] = np.nan_to_num(samples.orientations[0])
                frame.orientations[~samples.valid[0]] = (1.0, 0.0, 0.0, 0.0)
                frame.status[:] = np.where(samples.valid[0], wire.STATUS_OK, wire.STATUS_LOST)
                frame.strain = samples.strain[0].astype(np.float32)
                frame.strain_status = wire.STATUS_OK
                frame.studio_time_ns = studio
                frame.timecode = self.timecode.Timecode.from_unix_ns(studio, rate)
                frame.performer = performer
                sock.sendto(wire.encode(frame), ("127.0.0.1", self.port))
                self.sent[performer] += 1
                sequence += 1
            k += 1
            time.sleep(max(0.0, start + k / RATE_HZ - time.monotonic()))
        sock.close()


def _run(bpy, session, stream, seconds: float = 120.0, enough=lambda hips: False) -> dict:
    """Tick as the timer would while ``stream`` sends, for ``seconds`` or until
    ``enough`` (of the hips so far) holds, then end the stream; the hips (x, m) of every
    pose shown, by performer."""
    hips: dict[int, list[float]] = {}
    session.on_pose = lambda frame, performer, pose, late: hips.setdefault(performer, []).append(
        float(pose.hips_position[0, 0])
    )
    stream.start()
    end = time.monotonic() + seconds
    while time.monotonic() < end and not enough(hips):
        session.tick(bpy.context.scene)
        time.sleep(min(0.02, session.seconds_to_next_tick(bpy.context.scene)))
    stream.ended.set()
    stream.join()
    session.tick(bpy.context.scene)
    session.recheck_link_next_tick()
    session.tick(bpy.context.scene)
    return hips


def _thirty_poses_each(hips: dict) -> bool:
    return len(hips.get(0, ())) >= 30 and len(hips.get(1, ())) >= 30


def test_two_characters_follow_their_own_performers_and_a_stray_id_is_never_applied(
    bpy, empty_scene, ext_module
):
    live = ext_module("addon.blender.live_session")
    panels = ext_module("addon.ui.panels")
    lucy = ext_module("rigs.build_lucy").build_lucy_rig(empty_scene)
    ben = build_armature(bpy, "Ben", humanoid("mixamo", "A"))
    session = live.LiveSession(lucy.name, port=0).start()
    # Streams until each has shown 30 poses, however slow the ticks: a count after a
    # fixed stream (4 s) fell short on a loaded machine (25 of 30).
    stream = Stream(ext_module, session.receiver.port, seconds=120.0)
    profiles = stream.profiles(ext_module)
    session.profile = profiles[0]
    session.bind(ben.name, 1, profiles[1], target="fk")  # Ben has no IK controls
    try:
        hips = _run(bpy, session, stream, enough=_thirty_poses_each)
    finally:
        session.stop()
    status = session.status
    assert status.last_error == "" and status.locked, status
    assert set(hips) == {0, 1}  # the stray id drove nobody
    assert len(hips[0]) >= 30 and len(hips[0]) == len(hips[1])
    assert max(abs(x) for x in hips[0]) < 1.5  # never pulled towards 3 m or -50 m
    assert min(hips[1]) > 1.0 and max(hips[1]) < 5.0
    assert status.unknown_performers == {STRAY: stream.sent[STRAY]}
    assert status.clock_warning == ""
    lines = panels.performer_warnings(session)
    assert lines == [f"unknown performer ids, not applied: {STRAY} ({stream.sent[STRAY]} frames)"]
    assert panels.studio_clock_line(session).startswith("locked ")
    assert [c["id"] for c in session.cast()] == [0, 1]


def test_a_receiver_whose_clock_is_far_from_the_bridges_warns(bpy, lucy_rig, ext_module):
    live = ext_module("addon.blender.live_session")
    panels = ext_module("addon.ui.panels")
    session = live.LiveSession(lucy_rig.name, port=0).start()
    stream = Stream(ext_module, session.receiver.port, seconds=1.5, skew_s=-5.0)
    session.profile = stream.profiles(ext_module)[0]
    try:
        _run(bpy, session, stream, seconds=2.0)
    finally:
        session.stop()
    status = session.status
    # The offset is the fastest frame's transit plus the skew: a loaded machine delays
    # every frame's arrival by tens of milliseconds, so the tenths of a second shown
    # follow the measured offset, which must still be the 5 s skew.
    assert status.clock_offset_ms == pytest.approx(5000, abs=500)
    shown = f"{status.clock_offset_ms / 1000:+.1f} s from the bridge's studio clock"
    assert shown.startswith(("+4.", "+5.")) and shown in status.clock_warning
    assert status.clock_warning in panels.performer_warnings(session)
    assert status.late > 0  # the frames for "now" never arrive: the newest is shown, counted


def test_the_embedded_two_performer_studio_drives_two_characters_live(
    bpy, empty_scene, ext_module, tmp_path
):
    """The real bridge on ``bridge/studios/two-performers.toml`` (anna and ben, virtual
    performers with their own builds): each character gets its performer's profile from
    the bridge's cast and moves with it; no id is unknown or unbound."""
    import subprocess
    import sys

    from ...conftest import REPO
    from ...ports import free_udp_port

    live = ext_module("addon.blender.live_session")
    lucy = ext_module("rigs.build_lucy").build_lucy_rig(empty_scene)
    ben = build_armature(bpy, "Ben", humanoid("mixamo", "A"))
    session = live.LiveSession(lucy.name, port=0).start()
    session.bind(ben.name, 1, target="fk")
    studio = (REPO / "bridge" / "studios" / "two-performers.toml").read_text()
    studio = studio.replace("port = 47474", f"port = {session.receiver.port}")
    (tmp_path / "studio.toml").write_text(studio.replace(":40000", f":{free_udp_port()}"))
    # Streams until both have shown 30 poses, then is ended (the profiles come with the
    # bridge's status; a loaded machine ticks seldom).
    command = ["run", "--config", "studio.toml", "--emulate", "--seconds", str(UNTIL_ENDED_S)]
    bridge = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *command],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    hips: dict[int, list[float]] = {}
    session.on_pose = lambda frame, performer, pose, late: hips.setdefault(performer, []).append(
        float(pose.hips_position[0, 2])
    )
    ben_name, devices = ben.name, None

    def tick():
        nonlocal devices
        session.tick(bpy.context.scene)
        if devices is None and len(hips.get(1, ())) >= 10:  # both live: every device
            devices = [line.text for line in session.device_lines()]
        time.sleep(min(0.02, session.seconds_to_next_tick(bpy.context.scene)))

    try:
        stream_until(
            bridge,
            tick,
            lambda: _thirty_poses_each(hips) and np.ptp(hips[0]) > 0.01 and np.ptp(hips[1]) > 0,
            "30 poses of each, both moved",
        )
        session.recheck_link_next_tick()
        session.tick(bpy.context.scene)
        cast = session.cast()  # the names the bridge announces (its status, while live)
    finally:
        session.stop()
    status = session.status
    assert status.last_error == "" and status.locked and status.rate == "60", status
    heights = {c.performer: c.profile.height for c in session.characters}
    assert heights[0] == pytest.approx(1.70, abs=0.05) and heights[1] == pytest.approx(
        1.85, abs=0.05
    )
    assert len(hips[0]) >= 30 and len(hips[1]) == len(hips[0])
    assert np.ptp(hips[0]) > 0.01 and np.ptp(hips[1]) > 0.0  # both moved, each its own way
    assert status.unknown_performers == {} and status.unbound_performers == ()
    assert [c["name"] for c in cast] == ["anna", "ben"]
    # The second performer's body points have their own line, named by its rig.
    assert devices is not None and devices[0].startswith("body points: "), devices
    assert devices[1].startswith(f"{ben_name} (performer 1) body points: "), devices
