"""The calibration wizard on a live stream: the real bridge streams the simulated
performer doing the calibration sequence; the wizard captures each held pose and the new
profile drives Lucy (headless: the timer's function is called directly)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest

from .stub_layout import draw

pytestmark = pytest.mark.blender

HEIGHT = 1.82
PERFORMER = f"sim://calibration?height={HEIGHT}&seed=3&mount=points&speed=1"


def _free_port() -> int:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    return port


def test_the_wizard_calibrates_the_performer_on_the_live_stream(
    bpy, lucy_rig, tmp_path, ext_module
):
    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = port = _free_port()
    # The bridge's virtual performer doing the calibration sequence (sensors, strain
    # gauges and all). It also announces its own profile; the wizard's must replace it.
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
    )
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    session.start_calibration(height_guess_m=1.7, countdown_s=0.0, hold_s=1.0)
    log = draw(bpy, "LUCY_PT_calibration")
    assert any(e[0] == "label" and e[1].startswith("Step 1 of ") for e in log), log
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "run",
            "--config",
            str(config),
            "--emulate",
            "--seconds",
            "40",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    captured = []
    try:
        deadline = time.monotonic() + 100
        while session.calibration is not None and time.monotonic() < deadline:
            live.timer_tick()
            status = session.calibration.status if session.calibration else None
            if status is not None and status.captured:
                captured.append(status.captured_step)
            time.sleep(1 / 60)
        if session.calibration is not None:
            process.kill()
            _out, err = process.communicate()
            message = session.calibration.message
            pytest.fail(f"calibration incomplete: {captured}, {message}, {session.status}; {err}")
        assert session.profile.name == "calibrated performer"
        assert abs(session.profile.height - HEIGHT) < 0.02, session.profile.height
        stored = json.loads(settings.profile_json)
        assert abs(stored["height"] - session.profile.height) < 1e-9
        before = session.status.applied
        deadline = time.monotonic() + 30
        while session.status.applied < before + 10 and time.monotonic() < deadline:
            live.timer_tick()  # the calibrated profile drives Lucy
            time.sleep(1 / 60)
        assert session.status.applied >= before + 10, session.status
        assert session.status.last_error == ""
    finally:
        live.stop_session()
        process.kill()
        process.communicate()
    assert "session" not in captured  # only real step names
    assert captured[0] == "reference" and len(captured) >= 11, captured
