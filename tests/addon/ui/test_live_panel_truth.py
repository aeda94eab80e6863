"""The Live panel tells the truth, headless (the panel's draw on a stub layout, the real
bridge over UDP): one on-air line, every device's health with the bridge's own status,
capture -> shown per second, the delays drawn with or without a session, and after a
file is opened while live, the port the session really listens on."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from ...ports import free_udp_port
from .stub_layout import draw

pytestmark = pytest.mark.blender

PERFORMER = "sim://calisthenics?height=1.70&seed=1"


def _bridge_to(tmp_path, port: int, seconds: float) -> subprocess.Popen:
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    command = [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config)]
    return subprocess.Popen(
        [*command, "--seconds", str(seconds)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _tick_until(live, predicate, seconds=60.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        live.timer_tick()
        if predicate():
            return
        time.sleep(1 / 60)
    pytest.fail("the live session never got there")


def _labels(bpy):
    return [(e[1], e[2]) for e in draw(bpy, "LUCY_PT_live") if e[0] == "label"]


def test_the_delays_are_drawn_with_no_session_running(bpy, lucy_rig, ext_module):
    assert ext_module("addon.blender.live_session").active_session() is None
    log = draw(bpy, "LUCY_PT_live")
    for name in ("body_delay", "camera_delay", "lens_delay"):
        assert ("prop", name) in log, name


def test_the_panel_shows_on_air_devices_latency_then_the_bridges_death(
    bpy, lucy_rig, tmp_path, ext_module
):
    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port(pair=True)
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    process = _bridge_to(tmp_path, port, 3)
    try:
        _tick_until(
            live,
            lambda: session.status.applied >= 30 and session.bridge_status.latest() is not None,
        )
        labels = _labels(bpy)
        texts = [text for text, _icon in labels]
        assert ("on air: live", "REC") in labels, labels
        assert ("body points: 7 live, 0 stale, 0 lost", "CHECKMARK") in labels, labels
        assert ("camera: ok", "CHECKMARK") in labels, labels
        assert any(t.startswith("strain: ") for t in texts), texts
        bridge = [t for t in texts if t.startswith("bridge performer (")]
        assert bridge and ": connected, " in bridge[0] and " records" in bridge[0], texts
        assert any(t.startswith("bridge camera (") for t in texts), texts
        latency = [t for t in texts if t.startswith("capture -> shown ")]
        assert latency and "median/p95" in latency[0], texts
        assert any(t == f"listening on 127.0.0.1:{port}" for t in texts), texts
        process.communicate(timeout=60)
        _tick_until(live, lambda: session.status.state == "no signal", seconds=10)
        labels = _labels(bpy)
        headline = [t for t, icon in labels if t.startswith("on air: ")]
        assert headline and headline[0].startswith("on air: no signal for "), labels
        assert "the last pose" in headline[0]
        assert not any(t.startswith("on air: live") for t, _icon in labels)
        # Shows stop once the newest frame is stale (0.25 s); no signal comes at 1 s, so
        # the last second's window empties a moment later.
        nothing = "capture -> shown: nothing shown in the last second"
        _tick_until(live, lambda: nothing in [t for t, _icon in _labels(bpy)], seconds=3)
    finally:
        live.stop_session()
        process.kill()
        process.communicate()


def test_a_file_opened_while_live_shows_the_port_the_session_listens_on(
    bpy, lucy_rig, ext_module, built_rig_file
):
    """The session goes on (on air nothing is cut by opening a file); the panel shows
    the port it listens on, and says that the opened file's port applies at the next
    Start, so Stop/Start does not move silently."""
    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port(pair=True)
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    try:
        bpy.ops.wm.open_mainfile(filepath=str(built_rig_file))
        assert live.active_session() is session and session.receiver.port == port
        opened = bpy.context.scene.lucy.live
        assert opened.port == 47474  # the file's own setting, unchanged
        texts = [t for t, _icon in _labels(bpy)]
        assert f"listening on 127.0.0.1:{port}" in texts, texts
        note = [t for t in texts if "next Start" in t]
        assert note == [
            f"this file's Address/Port 127.0.0.1:47474 apply at the next Start "
            f"(the session listens on 127.0.0.1:{port})"
        ], texts
        assert any("opened while live" in t and "lucy.blend" in t for t in texts), texts
        # Set the file's port to the session's: nothing left to warn about.
        opened.port = port
        texts = [t for t, _icon in _labels(bpy)]
        assert not [t for t in texts if "next Start" in t], texts
    finally:
        live.stop_session()


def test_a_recording_the_disk_refuses_is_said_on_the_panel_and_live_goes_on(
    bpy, lucy_rig, tmp_path, ext_module
):
    """A file-size limit (RLIMIT_FSIZE, what a full disk does to a writer: a short write,
    then an error; Python ignores SIGXFSZ) set once the take has a few frames: the panel
    says the recording stopped and names the take, and the session stays live."""
    import resource

    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port(pair=True)
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    process = _bridge_to(tmp_path, port, 6)
    take = tmp_path / "full.take"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    try:
        _tick_until(live, lambda: session.status.applied >= 5)
        session.start_recording(take)
        _tick_until(live, lambda: take.exists() and take.stat().st_size > 4096)
        resource.setrlimit(resource.RLIMIT_FSIZE, (take.stat().st_size + 2048, hard))
        try:
            _tick_until(live, lambda: bool(session.receiver.recording_failure), seconds=20)
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        applied = session.status.applied
        _tick_until(live, lambda: session.status.applied > applied + 5)
        labels = _labels(bpy)
        stopped = [t for t, icon in labels if t.startswith("Recording stopped: ")]
        assert stopped and str(take) in stopped[0], labels
        assert ("on air: live", "REC") in labels, labels
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        live.stop_session()
        process.kill()
        process.communicate()
