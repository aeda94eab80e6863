"""The Live panel and its operators, headless: through bpy.ops, the properties, and the
panels' draw functions on a stub layout (timers never run in the bpy module, so the
timer's function is called directly)."""

from __future__ import annotations

import json
import re
import socket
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


def _tick_until(live, predicate, seconds=60.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        live.timer_tick()
        if predicate():
            return
        time.sleep(1 / 60)
    pytest.fail("the live session never got there")


def test_start_record_stop_bake_and_the_panel(bpy, lucy_rig, tmp_path, ext_module):
    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port()
    settings.take_folder = str(tmp_path / "takes")
    assert any(e[1] == "lucy.live_start" for e in draw(bpy, "LUCY_PT_live"))
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    assert not bpy.ops.lucy.live_start.poll()  # one session at a time
    session = live.active_session()
    process = _bridge_to(tmp_path, port, 6)
    try:
        _tick_until(live, lambda: session.status.applied >= 10)
        drawn = draw(bpy, "LUCY_PT_live")
        labels = [e[1] for e in drawn if e[0] == "label"]
        assert any(text.startswith("live: ") and "fps in" in text for text in labels), labels
        assert ("label", "hand.L", "CHECKMARK") in drawn
        assert any("Performer: " in text for text in labels)
        assert bpy.ops.lucy.live_record() == {"FINISHED"}
        assert session.receiver.recording
        # Named by slate and the bridge's timecode (its default: local time of day at 30).
        (take_file,) = (tmp_path / "takes").glob("*.take")
        assert re.fullmatch(r"take_\d\d-\d\d-\d\d-\d\d\.take", take_file.name), take_file
        hh, mm, ss, ff = (int(v) for v in take_file.stem[5:].split("-"))
        local = time.localtime()
        named_s = hh * 3600 + mm * 60 + ss + ff / 30
        now_s = local.tm_hour * 3600 + local.tm_min * 60 + local.tm_sec
        assert abs(now_s - named_s) % 86400 < 5 or abs(now_s - named_s) > 86395
        assert any(
            e[1] == "lucy.live_record" and "Stop and Bake" in e[2]
            for e in drawn + draw(bpy, "LUCY_PT_live")
        )
        _tick_until(live, lambda: len(session.recorded_times_s) >= 20)
        assert bpy.ops.lucy.live_record() == {"FINISHED"}  # stop and bake
        action = lucy_rig.animation_data.action
        assert action is not None and json.loads(action["lucy_bake"])["frames"] >= 20
        assert bpy.ops.lucy.live_stop() == {"FINISHED"}
    finally:
        live.stop_session()
        process.kill()
        process.communicate()
    assert live.active_session() is None
    assert settings.profile_json  # the bridge's profile is kept in the .blend
    camera_log = draw(bpy, "LUCY_PT_live_camera")
    assert ("operator", "lucy.camera_preset_save", "") in camera_log


def test_a_file_load_mid_stream_keeps_the_session_driving(
    bpy, lucy_rig, tmp_path, ext_module, built_rig_file
):
    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port()
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    process = _bridge_to(tmp_path, port, 6)
    try:
        _tick_until(live, lambda: session.status.applied >= 5)
        bpy.ops.wm.open_mainfile(filepath=str(built_rig_file))  # the old objects are dead
        before = session.status.applied
        _tick_until(live, lambda: session.status.applied >= before + 10)
        assert session.status.last_error == ""
        rig = bpy.data.objects["Lucy"]
        assert rig.pose.bones["hand_ik.L"].location.length > 0.0
    finally:
        live.stop_session()
        process.kill()
        process.communicate()


def test_disable_frees_the_port_and_enable_rebinds_it(bpy, lucy_ext, lucy_rig, ext_module):
    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port()
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    assert live.active_session() is not None
    bpy.ops.preferences.addon_disable(module=lucy_ext.__name__)
    try:
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", port))  # free again: the socket was closed
        probe.close()
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", port + 1))  # and the status port
        probe.close()
    finally:
        bpy.ops.preferences.addon_enable(module=lucy_ext.__name__)
    live = ext_module("addon.blender.live_session")
    bpy.context.scene.lucy.live.port = port
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    assert live.active_session().receiver.port == port
    assert bpy.ops.lucy.live_stop() == {"FINISHED"}


def test_camera_preset_round_trip_and_bad_file(bpy, empty_scene, tmp_path):
    settings = bpy.context.scene.lucy.live
    settings.mount_offset = (0.01, 0.12, 0.05)
    settings.nodal_shift_tele = 0.18
    settings.sensor_width = 8.8
    path = tmp_path / "camera.json"
    assert bpy.ops.lucy.camera_preset_save(filepath=str(path)) == {"FINISHED"}
    saved = json.loads(path.read_text())
    assert saved["mount_offset_m"] == pytest.approx([0.01, 0.12, 0.05])
    settings.mount_offset = (0.0, 0.0, 0.0)
    settings.sensor_width = 9.59
    assert bpy.ops.lucy.camera_preset_load(filepath=str(path)) == {"FINISHED"}
    assert tuple(settings.mount_offset) == pytest.approx((0.01, 0.12, 0.05))
    assert settings.sensor_width == pytest.approx(8.8)
    assert settings.nodal_shift_tele == pytest.approx(0.18)
    bad = tmp_path / "bad.json"
    bad.write_text('{"zoom_range": 3}')
    with pytest.raises(RuntimeError, match=r"bad\.json"):
        bpy.ops.lucy.camera_preset_load(filepath=str(bad))


def test_a_profile_loaded_is_kept_in_the_blend_and_saved_back_as_json(bpy, tmp_path, ext_module):
    profile_mod = ext_module("addon.core.profile")
    settings_mod = ext_module("addon.blender.live_settings")
    performers = ext_module("bridge.performers")
    source = profile_mod.PerformerProfile.from_dict(
        performers.open_performer("sim://calibration?height=1.62&seed=2").calibration()
    )
    path = tmp_path / "performer.json"
    source.save(path)
    if settings_mod.stored_profile(bpy.context.scene.lucy.live) is None:
        assert not bpy.ops.lucy.live_save_profile.poll()  # nothing to save yet
    assert bpy.ops.lucy.live_load_profile(filepath=str(path)) == {"FINISHED"}
    kept = settings_mod.stored_profile(bpy.context.scene.lucy.live)
    assert kept is not None and abs(kept.height - 1.62) < 1e-6
    log = draw(bpy, "LUCY_PT_live")
    assert ("operator", "lucy.live_save_profile", "") in [e for e in log if e[0] == "operator"]
    out = tmp_path / "exported.json"
    assert bpy.ops.lucy.live_save_profile(filepath=str(out)) == {"FINISHED"}
    assert json.loads(out.read_text()) == json.loads(path.read_text())
    # A bad file: a clear error naming it, and the profile in use is kept.
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "lucy-live.performer-profile", "version": 1}')
    with pytest.raises(RuntimeError, match=r"broken\.json"):
        bpy.ops.lucy.live_load_profile(filepath=str(broken))
    again = settings_mod.stored_profile(bpy.context.scene.lucy.live)
    assert again is not None and again.to_dict() == kept.to_dict()


def test_performers_list_binds_rigs_saves_and_loads_a_preset(bpy, lucy_rig, tmp_path, ext_module):
    from ...humanoids import build_armature, humanoid

    settings_mod = ext_module("addon.blender.live_settings")
    live = bpy.context.scene.lucy.live
    ben = build_armature(bpy, "Ben", humanoid("mixamo", "A"))
    live.rig = lucy_rig
    assert bpy.ops.lucy.live_performer_add() == {"FINISHED"}
    assert live.performers[0].performer == 1  # the first id not yet bound
    live.performers[0].rig = ben
    log = draw(bpy, "LUCY_PT_live")
    assert ("template_list", "LUCY_UL_performers", "performers") in log
    session = settings_mod.session_from_settings(bpy.context.scene)
    assert [(c.performer, c.rig_name) for c in session.characters] == [
        (0, lucy_rig.name),
        (1, "Ben"),
    ]
    path = tmp_path / "studio-a.json"
    assert bpy.ops.lucy.live_performers_save(filepath=str(path)) == {"FINISHED"}
    assert bpy.ops.lucy.live_performer_remove() == {"FINISHED"}
    assert len(live.performers) == 0
    assert bpy.ops.lucy.live_performers_load(filepath=str(path)) == {"FINISHED"}
    assert [(i.performer, i.rig.name) for i in live.performers] == [(1, "Ben")]
    # The same rig twice: refused with both performers named, nothing started.
    live.performers[0].rig = lucy_rig
    with pytest.raises(ValueError, match=r"rig 'Lucy' is bound to performers 0 and 1"):
        settings_mod.session_from_settings(bpy.context.scene)
    # A preset naming a rig this file lacks: refused, naming it; the list is unchanged.
    data = json.loads(path.read_text())
    data["bindings"][1]["rig"] = "Nobody"
    other = tmp_path / "studio-b.json"
    other.write_text(json.dumps(data))
    with pytest.raises(RuntimeError, match=r"studio-b\.json: no armature named 'Nobody'"):
        bpy.ops.lucy.live_performers_load(filepath=str(other))
    assert [(i.performer, i.rig.name) for i in live.performers] == [(1, "Lucy")]


def test_the_live_settings_publish_to_render_nodes(bpy, lucy_rig, ext_module):
    """Lucy > Live's Render Nodes address and port: the session made from the settings
    publishes its state there; empty publishes nothing."""
    settings_mod = ext_module("addon.blender.live_settings")
    control = ext_module("addon.program.control")
    profile_cls = ext_module("addon.core.profile").PerformerProfile
    performers = ext_module("bridge.performers")
    live = bpy.context.scene.lucy.live
    live.rig = lucy_rig
    settings_mod.store_profile(
        live, profile_cls.from_dict(performers.open_performer(PERFORMER).calibration())
    )
    live.port = free_udp_port(pair=True)
    assert live.control_address == "" and live.control_port == 47476
    assert settings_mod.session_from_settings(bpy.context.scene).control is None
    log = draw(bpy, "LUCY_PT_live")
    assert ("prop", "control_address") in log and ("prop", "control_port") in log
    with control.ControlListener(0, "127.0.0.1", source="127.0.0.1") as node:
        live.control_address, live.control_port = "127.0.0.1", node.port
        session = settings_mod.session_from_settings(bpy.context.scene).start()
        try:
            session.tick(bpy.context.scene)
            deadline = time.monotonic() + 10
            while node.latest() is None and time.monotonic() < deadline:
                time.sleep(0.01)
        finally:
            session.stop()
        state = node.latest()
    assert state is not None and state.profiles[0]["height"] == pytest.approx(1.70, abs=0.05)
    assert state.delays.body_frames == live.body_delay
