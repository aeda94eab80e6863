"""The live session tells the truth, in the real bpy with the real bridge over UDP: after
the bridge dies nothing is "applied" and the state says holding, then no signal; frames
whose every body point is lost apply no pose; capture -> shown is the delay plus the
tick; edits of the Live settings reach the running session on its next tick."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest

from ...bridge_record import UNTIL_ENDED_S, stream_until

pytestmark = pytest.mark.blender

PERFORMER = "sim://calisthenics?height=1.70&seed=1"


def _bridge(tmp_path, port: int, seconds: float) -> subprocess.Popen:
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "run",
            "--config",
            str(config),
            "--seconds",
            str(seconds),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _tick_for(session, scene, seconds: float, log: list) -> None:
    """Tick at about 30 Hz for ``seconds``; log (age of the newest frame before the tick,
    applied, state) per tick."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        age = session.receiver.seconds_since_newest()
        applied = session.tick(scene)
        log.append((age, applied, session.status.state))
        time.sleep(1 / 30)


@pytest.mark.parametrize("locked", [True, False], ids=["locked", "free"])
def test_after_the_bridge_dies_nothing_is_applied_and_the_state_says_so(
    bpy, lucy_rig, tmp_path, ext_module, locked
):
    live = ext_module("addon.blender.live_session")
    scene = bpy.context.scene
    session = live.LiveSession(lucy_rig.name, port=0, lock_to_studio=locked).start()
    process = _bridge(tmp_path, session.receiver.port, UNTIL_ENDED_S)
    before, after = [], []
    latency = None

    def tick():
        nonlocal latency
        _tick_for(session, scene, 0.1, before)
        if session.status.state == "live" and session.status.applied > 20:
            latency = session.capture_to_shown()

    try:
        # The bridge dies (SIGTERM) once the session has been live for 20 poses and
        # measured its latency on 10 shown, however slow the ticks.
        stream_until(
            process,
            tick,
            lambda: latency is not None and latency[2] >= 10,
            "20 poses applied and 10 shown timed",
        )
        _tick_for(session, scene, 1.8, after)
        stats = session.receiver.stats()
        line = session.on_air_line()
    finally:
        session.stop()
    assert session.status.applied > 20, before[-5:]
    stale = session.receiver.stale_after_s
    # No pose "applied" once the newest frame is older than the stale time.
    assert not [row for row in after if row[0] is not None and row[0] > stale + 0.01 and row[1]]
    states = [row[2] for row in after]
    assert "holding" in states, states
    assert states[-1] == "no signal", states
    assert line.startswith("no signal for ") and "the last pose" in line, line
    if locked:  # and the timecode of the pose held
        label = str(
            ext_module("common.timecode").Timecode(
                session.last_shown_frame, session.status.timecode_rate
            )
        )
        assert line.endswith(f"; last shown {label}"), line
    assert stats.applied_per_s == 0 and stats.frames_per_s == 0
    # Capture -> shown while live: the body delay (frames at the studio's or the scene's
    # rate) plus the tick; far more than the 0.3 ms send -> arrival.
    assert latency is not None
    median, p95, shown = latency
    delay_ms = session.delays.body_frames * session.frame_seconds(scene) * 1000
    assert shown >= 10
    assert delay_ms - 2 <= median <= delay_ms + 60, (median, delay_ms)
    assert median <= p95 <= delay_ms + 150, (p95, delay_ms)


def test_frames_whose_every_point_is_lost_apply_no_pose(bpy, lucy_rig, tmp_path, ext_module):
    """The bridge stops; a sender goes on with frames whose every body point is lost (a
    suit unplugged at the bridge): fresh frames, nothing usable: holding, not applied."""
    live = ext_module("addon.blender.live_session")
    wire = ext_module("common.wire")
    scene = bpy.context.scene
    session = live.LiveSession(lucy_rig.name, port=0, lock_to_studio=False).start()
    port = session.receiver.port
    process = _bridge(tmp_path, port, UNTIL_ENDED_S)
    try:
        log = []
        stream_until(
            process,
            lambda: _tick_for(session, scene, 0.1, log),
            lambda: session.status.applied > 10,
            "10 poses applied",
        )
        applied = session.status.applied
        assert applied > 10
        sequence = session.receiver.newest().sequence
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rows = []
        for k in range(60):
            now = time.monotonic_ns()
            frame = wire.Frame(sequence=sequence + 1 + k, capture_time_ns=now, sent_time_ns=now)
            frame.status[:] = wire.STATUS_LOST
            sender.sendto(wire.encode(frame), ("127.0.0.1", port))
            time.sleep(1 / 60)
            rows.append((session.tick(scene), session.status.state))
        sender.close()
        line = session.on_air_line()
        devices = [d.text for d in session.device_lines()]
    finally:
        session.stop()
    # The ring's frames from before still bracket "now minus delay" for a few ticks.
    assert not any(applied_now for applied_now, _state in rows[20:]), rows
    assert rows[-1][1] == "holding", rows
    assert session.status.applied < applied + 20
    assert "every body point stale or lost" in line, line
    assert devices[0] == (
        "body points: 0 live, 0 stale, 7 lost "
        "(lost: waist, neck, head, hand.L, hand.R, foot.L, foot.R)"
    )


def test_edits_of_the_live_settings_reach_the_running_session_on_its_next_tick(
    bpy, lucy_rig, ext_module
):
    live = ext_module("addon.blender.live_session")
    settings_mod = ext_module("addon.blender.live_settings")
    profile_cls = ext_module("addon.core.profile").PerformerProfile
    performers = ext_module("bridge.performers")
    from ...ports import free_udp_port

    settings = bpy.context.scene.lucy.live
    settings.rig = lucy_rig
    settings_mod.store_profile(
        settings, profile_cls.from_dict(performers.open_performer(PERFORMER).calibration())
    )
    settings.port = free_udp_port(pair=True)
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    try:
        assert session.delays.body_frames == 2.0
        settings.body_delay = 6.0
        settings.camera_delay = 4.5
        settings.lens_delay = 3.0
        settings.zoom_max = 3000
        settings.sensor_width = 8.8
        live.timer_tick()
        assert session.delays.body_frames == 6.0
        assert session.delays.camera_frames == 4.5 and session.delays.lens_frames == 3.0
        assert session.lens.zoom_range.maximum == 3000
        assert session.lens.sensor_width_mm == pytest.approx(8.8)
        settings.drive_camera = False
        live.timer_tick()
        assert session.drive_camera is False
        # The method and the drive target: the rig is prepared again for them.
        settings.method, settings.target = "naive", "fk"
        live.timer_tick()
        assert (session.method.value, session.target.value) == ("naive", "fk")
        assert session.primary.prepared is not None
        assert type(session.primary.solver).__name__ == "NaiveRetargeter"
        # A stored lens table that does not parse: the lens in use is kept, the panel's
        # line names the field, and the body goes on.
        lens = session.lens
        settings.lens_tables_json = "{not json"
        live.timer_tick()
        assert session.lens is lens
        assert "lens" in session.status.settings_error, session.status.settings_error
        settings.lens_tables_json = ""
        live.timer_tick()
        assert session.status.settings_error == ""
    finally:
        live.stop_session()


def test_a_session_made_in_code_is_not_overridden_by_the_scene_settings(bpy, lucy_rig, ext_module):
    """``lucy live`` and render nodes configure their session themselves: the scene's
    Live settings (defaults, or another operator's) never replace their delays."""
    live = ext_module("addon.blender.live_session")
    session = live.LiveSession(
        lucy_rig.name, port=0, delays=live.LiveDelays(body_frames=5.0)
    ).start()
    try:
        bpy.context.scene.lucy.live.body_delay = 1.0
        session.tick(bpy.context.scene)
        assert session.delays.body_frames == 5.0
    finally:
        session.stop()
