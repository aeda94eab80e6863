"""The calibration wizard on the live stream, end to end: the real bridge streams the
simulated performer doing the calibration sequence over UDP; the wizard, driven through
its operators and the live tick (headless: the timer's function called directly),
captures each held pose; the profile matches the simulated performer's own, is kept in
the .blend and drives Lucy."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from ...ports import free_udp_port

pytestmark = pytest.mark.blender

HEIGHT = 1.82
# Three times the script's speed: each pose held 0.5 s, 0.33 s moves, 10 s a round.
SPEED = 3
ROUND_S = 30.0 / SPEED
HOLD_S = 0.35
PERFORMER = f"sim://calibration?height={HEIGHT}&seed=3&mount=points&speed={SPEED}"
# Tolerances against the performer's true profile (metres; degrees; raw strain).
HEIGHT_TOL = 0.01
SEGMENT_TOL = 0.01
LANDMARK_TOL = 0.02
MOUNT_TOL_DEG = 1.0
STRAIN_TOL = 0.02


def _start(bpy, tmp_path, live, seconds: float):
    """The live session started by its operator, the wizard by its own, then the bridge
    (so that the performer's first pose is the reference)."""
    settings = bpy.context.scene.lucy.live
    settings.port = port = free_udp_port()
    settings.calibration_countdown = 0.0  # the scripted performer does not wait
    settings.calibration_hold = HOLD_S
    settings.calibration_height = 1.70
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
    )
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    session = live.active_session()
    try:
        assert bpy.ops.lucy.calibrate_start() == {"FINISHED"}
        assert session.calibration.session.detector.hold_s == pytest.approx(HOLD_S)
    except BaseException:
        live.stop_session()
        raise
    command = ["run", "--config", str(config), "--seconds", str(seconds)]
    process = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return session, process


def _run_wizard(live, session, process, *, timeout_s: float, on_capture=None, tick_s=1 / 120):
    """Tick every ``tick_s`` seconds until the wizard is done; the captured steps in
    order, with their times."""
    wizard = session.calibration
    captured: list[tuple[str, float]] = []
    last = None
    deadline = time.monotonic() + timeout_s
    while session.calibration is not None and time.monotonic() < deadline:
        live.timer_tick()
        status = wizard.status
        if status is not None and status is not last:
            last = status
            if status.captured:
                captured.append((status.captured_step, time.monotonic()))
                if on_capture is not None:
                    on_capture(status.captured_step)
        time.sleep(tick_s)
    if session.calibration is not None:
        process.kill()
        _out, err = process.communicate()
        pytest.fail(
            f"calibration incomplete: {captured}, {wizard.message!r}, {wizard.status}, "
            f"{session.status}, {session.receiver.stats()}; bridge: {err}"
        )
    return captured


def _errors(profile, truth) -> dict[str, float]:
    """The largest difference of each kind between a profile and the true one."""
    dots = np.abs(np.sum(profile.sensor_orientations * truth.sensor_orientations, axis=-1))
    return {
        "height": abs(profile.height - truth.height),
        "segments": max(abs(profile.segments[k] - v) for k, v in truth.segments.items()),
        "joints": max(
            float(np.linalg.norm(profile.offsets[k] - truth.offsets[k]))
            for k in ("shoulder.L", "shoulder.R", "hip.L", "hip.R", "head")
        ),
        "heights": max(
            abs(profile.waist_height - truth.waist_height),
            abs(profile.neck_base_height - truth.neck_base_height),
        ),
        "landmarks": max(
            float(np.linalg.norm(profile.landmarks[k][1] - offset))
            for k, (_segment, offset) in truth.landmarks.items()
        ),
        "mounts_deg": float(np.degrees(2 * np.arccos(np.clip(dots, 0, 1))).max()),
        "strain": float(
            max(
                np.abs(profile.strain_open - truth.strain_open).max(),
                np.abs(profile.strain_closed - truth.strain_closed).max(),
            )
        ),
    }


def _assert_matches(profile, truth) -> None:
    errors = _errors(profile, truth)
    print(f"calibrated {profile.height:.4f} m, true {truth.height:.4f} m; largest errors:")
    print("  " + ", ".join(f"{k} {v:.4f}" for k, v in errors.items()))
    assert set(profile.landmarks) == set(truth.landmarks)
    for name, (segment, _offset) in truth.landmarks.items():
        assert profile.landmarks[name][0] == segment, name
    assert errors["height"] < HEIGHT_TOL, errors
    assert errors["segments"] < SEGMENT_TOL, errors
    assert errors["joints"] < SEGMENT_TOL, errors
    assert errors["heights"] < SEGMENT_TOL, errors
    assert errors["landmarks"] < LANDMARK_TOL, errors
    assert errors["mounts_deg"] < MOUNT_TOL_DEG, errors
    assert errors["strain"] < STRAIN_TOL, errors


def _true_profile(session, ext_module):
    """The simulated performer's own profile, as the bridge announces it."""
    profiles = session.bridge_status.performer_profiles()
    return ext_module("addon.core.profile").PerformerProfile.from_dict(profiles["performer"])


def _drives_lucy(live, session) -> None:
    before = session.status.applied
    deadline = time.monotonic() + 20
    while session.status.applied < before + 10 and time.monotonic() < deadline:
        live.timer_tick()
        time.sleep(1 / 60)
    assert session.status.applied >= before + 10, session.status
    assert session.status.last_error == "", session.status


def _stop(process) -> None:
    process.kill()
    process.communicate()


def test_the_wizard_calibrates_the_performer_on_the_live_stream(
    bpy, lucy_rig, tmp_path, ext_module
):
    live = ext_module("addon.blender.live_session")
    steps = ext_module("addon.core.calibration").STEP_NAMES
    session, process = _start(bpy, tmp_path, live, seconds=3 * ROUND_S)
    try:
        captured = _run_wizard(live, session, process, timeout_s=2.5 * ROUND_S + 20)
        assert [name for name, _ in captured] == list(steps)
        profile = session.profile
        assert profile.name == "calibrated performer"
        _assert_matches(profile, _true_profile(session, ext_module))
        # Kept in the .blend, and driving Lucy at once.
        settings = bpy.context.scene.lucy.live
        assert json.loads(settings.profile_json)["height"] == pytest.approx(profile.height)
        _drives_lucy(live, session)
        assert session.profile is profile
    finally:
        live.stop_session()
        _stop(process)
    # Saved and opened again: the next live session starts on the calibrated profile.
    path = tmp_path / "calibrated.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.context.scene.lucy.live.profile_json == ""
    bpy.ops.wm.open_mainfile(filepath=str(path))
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    try:
        again = live.active_session().profile
        assert again.name == "calibrated performer"
        assert again.height == pytest.approx(profile.height, abs=1e-9)
    finally:
        live.stop_session()


def test_a_slow_tick_still_judges_each_hold_on_every_frame(bpy, lucy_rig, tmp_path, ext_module):
    """Ticks 0.3 s apart (a loaded operator machine): the newest frame of each tick alone
    would give a 0.5 s pose two or three looks, too few to time a 0.35 s hold, and a
    reference taken late, once the fists had closed (the old wizard never got past
    ``arms_hanging``); every frame since the wizard began is fed instead, so each step is
    captured in order and the profile matches, as on a quick tick."""
    live = ext_module("addon.blender.live_session")
    steps = ext_module("addon.core.calibration").STEP_NAMES
    session, process = _start(bpy, tmp_path, live, seconds=3 * ROUND_S)
    wizard = session.calibration
    try:
        captured = _run_wizard(live, session, process, timeout_s=2 * ROUND_S + 20, tick_s=0.3)
        assert [name for name, _ in captured] == list(steps)
        # Timed on the bridge's capture clock, so a loaded machine cannot blur it: within
        # one round (a second only if a tick stalled longer than the receiver's 2 s ring).
        starts = {name: float(pose.frames.times_s[0]) for name, pose in wizard.session.held.items()}
        assert starts[steps[-1]] - starts[steps[0]] < 2 * ROUND_S, starts
        _assert_matches(session.profile, _true_profile(session, ext_module))
    finally:
        live.stop_session()
        _stop(process)


def test_a_step_redone_in_the_middle_is_taken_from_the_next_round(
    bpy, lucy_rig, tmp_path, ext_module
):
    live = ext_module("addon.blender.live_session")
    steps = list(ext_module("addon.core.calibration").STEP_NAMES)
    session, process = _start(bpy, tmp_path, live, seconds=4 * ROUND_S)
    wizard = session.calibration
    redone = []

    def redo_the_hips(step: str) -> None:
        if step == "hands_on_hips" and not redone:
            first = wizard.session.held["hands_on_hips"].frames
            redone.append(float(first.times_s[0]))
            # The last captured step again (the operator's default).
            assert bpy.ops.lucy.calibrate_redo() == {"FINISHED"}
            assert wizard.session.current.name == "hands_on_hips"
            assert "hands_on_hips" not in wizard.session.held

    try:
        captured = _run_wizard(
            live, session, process, timeout_s=3.5 * ROUND_S + 20, on_capture=redo_the_hips
        )
        names = [name for name, _ in captured]
        hips = steps.index("hands_on_hips")
        assert names == steps[: hips + 1] + steps[hips:], names
        # The performer's next hands on hips, a round later; the steps before it kept.
        again = wizard.session.held["hands_on_hips"].frames
        assert again.times_s[0] - redone[0] == pytest.approx(ROUND_S, abs=0.3)
        _assert_matches(session.profile, _true_profile(session, ext_module))
        _drives_lucy(live, session)
    finally:
        live.stop_session()
        _stop(process)


def test_the_wizard_feeds_each_frame_after_its_start_once_and_across_a_restarted_bridge(
    ext_module,
):
    """Frames are fed once each, by capture time: none captured before the wizard began
    (its countdown's end, mapped onto the bridge's clock by the receiver), every one
    after it however seldom the wizard is called, then on across a bridge started again
    (its numbers from 0, its capture clock later). Frames are made with the extension's
    own wire module (a second copy of the project's modules under their plain names
    would fail the run), each sent as it is captured, as the bridge does."""
    wire = ext_module("common.wire")
    receiver = ext_module("addon.live").LiveReceiver(0).start()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent: list[int] = []

    def send(first: int, count: int, clock_offset_ns: int = 0) -> None:
        before = receiver.stats().received
        for k in range(first, first + count):
            frame = wire.Frame(sequence=k, capture_time_ns=time.monotonic_ns() + clock_offset_ns)
            frame.status[:] = wire.STATUS_OK
            frame.positions[:, 1] = np.arange(7)
            frame.positions[:, 2] = 1.0
            frame.sent_time_ns = frame.capture_time_ns
            sender.sendto(wire.encode(frame), ("127.0.0.1", receiver.port))
            sent.append(frame.capture_time_ns)
            time.sleep(0.01)
        deadline = time.monotonic() + 20
        while receiver.stats().received < before + count:
            assert time.monotonic() < deadline, f"{count} frames did not arrive"
            time.sleep(0.005)

    try:
        send(0, 5)  # before the wizard: never fed
        wizard = ext_module("addon.blender.live_calibration").CalibrationWizard.begin(
            countdown_s=0.0, hold_s=30.0
        )
        send(5, 5)
        assert wizard.feed_new_frames(receiver) is None
        assert wizard.last_capture_ns == sent[9]
        # One hold, timed from the first frame after the start (frame 5), not frame 0.
        held_s = wizard.status.progress * 30.0
        assert held_s == pytest.approx((sent[9] - sent[5]) / 1e9, abs=1e-6)
        assert wizard.feed_new_frames(receiver) is None  # nothing new: nothing fed
        assert wizard.last_capture_ns == sent[9]
        send(10, 10)
        wizard.feed_new_frames(receiver)
        assert wizard.last_capture_ns == sent[19]
        assert wizard.status.progress * 30.0 == pytest.approx((sent[19] - sent[5]) / 1e9)
        send(0, 5, clock_offset_ns=5_000_000_000)  # restarted: numbers from 0, clock later
        assert receiver.stats().restarts == 1
        wizard.feed_new_frames(receiver)
        assert wizard.last_capture_ns == sent[-1]
    finally:
        sender.close()
        receiver.stop()
