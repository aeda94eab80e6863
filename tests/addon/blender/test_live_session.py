"""The live session in the real bpy: the real bridge streams UDP, the tick drives Lucy."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from ...bridge_record import UNTIL_ENDED_S, stream_until

pytestmark = pytest.mark.blender

PERFORMER = "sim://calisthenics?height=1.70&seed=1"


def _bridge(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


@pytest.fixture
def profile(tmp_path, ext_module):
    path = tmp_path / "performer.json"
    process = _bridge("profile", PERFORMER, "--out", str(path))
    _out, err = process.communicate(timeout=120)
    assert process.returncode == 0, err
    return ext_module("addon.core.profile").PerformerProfile.load(path)


def test_the_bridge_stream_drives_lucy_and_the_camera(bpy, lucy_rig, tmp_path, ext_module):
    """No profile given by hand: the bridge announces its virtual performer's."""
    live = ext_module("addon.blender.live_session")
    scene = bpy.context.scene
    session = live.LiveSession(lucy_rig.name, port=0).start()
    port = session.receiver.port
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    process = _bridge("run", "--config", str(config), "--seconds", str(UNTIL_ENDED_S))
    rest = lucy_rig.pose.bones["hand_ik.L"].location.copy()

    def tick():
        session.tick(scene)
        time.sleep(1 / 30)

    try:
        stream_until(
            process,
            tick,
            lambda: session.status.applied >= 30 and session.receiver.stats().received >= 120,
            "30 poses applied from 2 s of frames",
        )
        stats = session.receiver.stats()
    finally:
        session.stop()
    assert session.status.last_error == ""
    assert session.profile is not None and abs(session.profile.height - 1.70) < 0.05
    assert session.status.applied >= 30, session.status
    assert stats.received >= 120 and stats.malformed == 0
    assert stats.applied == session.status.applied
    moved = lucy_rig.pose.bones["hand_ik.L"].location - rest
    assert moved.length > 0.01
    camera = bpy.data.objects["Studio camera"]
    assert scene.camera == camera and 8.0 <= camera.data.lens <= 171.0
    # The port is free again: another receiver (here a plain socket) can bind it.
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", port))
    probe.close()


def test_the_written_pose_is_the_solvers_pose(bpy, lucy_rig, profile, ext_module):
    """One solved frame written by the live path puts Lucy's landmarks where the core put
    them (Blender's IK constraints solve the limbs from the keyed controls)."""
    live = ext_module("addon.blender.live_session")
    retarget = ext_module("addon.core.retarget")
    character = ext_module("addon.blender.character").character_from_armature(lucy_rig)
    performers = ext_module("bridge.performers")
    samples = performers.open_performer(PERFORMER).sample(np.array([2.0]))
    pose = retarget.Retargeter(profile, character).solve(samples)
    session = live.LiveSession(lucy_rig.name, profile)
    session.tick(bpy.context.scene)  # prepares the rig (no frames: nothing applied)
    assert session.status.state == "waiting"
    session.write_pose(lucy_rig, pose)
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    expected = pose.landmarks()
    for name in ("LM-palm.L", "LM-palm.R", "LM-sole.L", "LM-face"):
        empty = bpy.data.objects[name].evaluated_get(depsgraph)
        got = np.array(empty.matrix_world.translation)
        assert np.linalg.norm(got - expected[name][0]) < 1e-3, name
    session.stop()


LANDMARKS = ("LM-palm.L", "LM-palm.R", "LM-sole.L", "LM-sole.R", "LM-face", "LM-knee.L")


def _landmarks(bpy):
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return np.array(
        [bpy.data.objects[n].evaluated_get(depsgraph).matrix_world.translation for n in LANDMARKS]
    )


def test_record_then_bake_plays_back_what_was_shown_live(bpy, lucy_rig, tmp_path, ext_module):
    """Stop bakes the recorded take with the session's profile, tables, target and delays,
    keyed at the capture times shown: the action gives the live pose at every frame."""
    live = ext_module("addon.blender.live_session")
    scene = bpy.context.scene
    session = live.LiveSession(
        lucy_rig.name, port=0, delays=live.LiveDelays(body_frames=2.0, camera_frames=3.5)
    ).start()
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {session.receiver.port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    # Streams until the 40 poses are shown, however slow the ticks (then killed).
    process = _bridge("run", "--config", str(config), "--seconds", str(UNTIL_ENDED_S))
    shown = []
    try:
        deadline = time.monotonic() + 120
        while session.status.applied < 5 and time.monotonic() < deadline:
            session.tick(scene)
            time.sleep(1 / 60)
        session.start_recording(tmp_path / "live.take")
        while len(shown) < 40 and time.monotonic() < deadline:
            before = len(session.recorded_times_s)
            applied = session.tick(scene)
            if applied and len(session.recorded_times_s) > before:
                camera = bpy.data.objects["Studio camera"]
                # Its key: locked to the studio clock, the session also solved the frames
                # its timer missed (keyed too, between the shown ones).
                key = len(session.recording.solved_times_s)
                shown.append(
                    (key, _landmarks(bpy), np.array(camera.matrix_world), camera.data.lens)
                )
            time.sleep(1 / 30)
        result = session.stop_recording_and_bake(scene)
    finally:
        session.stop()
        process.kill()
        process.communicate()
    assert len(shown) == 40 and result.frames == len(session.recording.solved_times_s)
    worst = worst_camera = worst_lens = 0.0
    for frame, landmarks, camera_matrix, lens in shown:
        scene.frame_set(frame)
        worst = max(worst, float(np.abs(_landmarks(bpy) - landmarks).max()))
        camera = bpy.data.objects["Studio camera"]
        worst_camera = max(
            worst_camera, float(np.abs(np.array(camera.matrix_world) - camera_matrix).max())
        )
        worst_lens = max(worst_lens, abs(camera.data.lens - lens))
    assert worst < 1e-3, f"baked landmarks {worst * 1000:.2f} mm from the live ones"
    assert worst_camera < 1e-4 and worst_lens < 1e-3, (worst_camera, worst_lens)
