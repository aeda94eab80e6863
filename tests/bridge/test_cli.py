"""``lucy-bridge`` as users run it: separate processes, real ptys and sockets, kill -9."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lucy_live.bridge import cli
from lucy_live.common import take, wire
from lucy_live.common.body import BODY_POINTS
from lucy_live.common.timecode import Rate, Timecode

from ..ports import free_udp_port
from ..wire_v1 import encode_v1

REPO = Path(__file__).resolve().parents[2]


def lucy_bridge(*args: str, **kwargs) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *args],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


@pytest.mark.parametrize("command", ["run", "record", "replay", "dump", "monitor", "emulate"])
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main([command, "--help"])
    assert exit_info.value.code == 0
    assert "usage: lucy-bridge " + command in capsys.readouterr().out


def test_bad_config_is_refused_before_anything_starts(tmp_path, capsys):
    path = tmp_path / "studio.toml"
    path.write_text('[[device]]\nurl = "flock:///dev/ttyS0?birds=99"\n')
    assert cli.main(["run", "--config", str(path)]) == 2
    error = capsys.readouterr().err
    assert "studio.toml: device[0].url:" in error and "birds=99" in error


def test_emulate_process_then_record_process_then_dump_and_replay(tmp_path):
    link = tmp_path / "fastrak"
    emulator = lucy_bridge(
        "emulate",
        "fastrak",
        "--link",
        str(link),
        "--motion",
        "sim://clap?seed=2&speed=1",
        "--points",
        "waist,head",
    )
    try:
        deadline = time.monotonic() + 20
        while not link.exists():
            assert emulator.poll() is None, emulator.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        studio = tmp_path / "studio.toml"
        studio.write_text(
            f"[output]\nport = {free_udp_port()}\n[[device]]\n"
            f'url = "fastrak://{link}?format=binary&stations=1,2"\n'
            'points = { 1 = "waist", 2 = "head" }\n'
        )
        out = tmp_path / "take.take"
        recorder = lucy_bridge(
            "record", "--config", str(studio), "--out", str(out), "--seconds", "1.0"
        )
        _, err = recorder.communicate(timeout=30)
        assert recorder.returncode == 0, err
    finally:
        emulator.send_signal(signal.SIGINT)
        emulator.communicate(timeout=10)
    loaded = take.load(out)
    # Until the tracker's first record the fallback clock sends frames with the points lost.
    first_ok = next(i for i, f in enumerate(loaded.frames) if f.status[0] == wire.STATUS_OK)
    streamed = loaded.frames[first_ok:]
    # 120 Hz shared by 2 stations: 60 cycles/s, one frame each, for what is left of the
    # second after the set-up (the count is loose; the spacing says the rate).
    assert 20 <= len(streamed) <= 70
    spacing = np.median(np.diff([f.capture_time_ns for f in streamed])) / 1e9
    assert 1 / 80 < spacing < 1 / 45
    assert all((f.status[[0, 2]] == wire.STATUS_OK).all() for f in streamed)
    assert all(f.status[1] == wire.STATUS_ABSENT for f in streamed)

    dump = lucy_bridge("dump", str(out), "--json")
    lines, _ = dump.communicate(timeout=30)
    records = [json.loads(line) for line in lines.splitlines()]
    assert records[0]["header"]["studio"]["device"][0]["points"] == {"1": "waist", "2": "head"}
    assert len(records) == len(loaded.frames) + 2
    assert set(records[1]["points"]) == {"waist", "head"}
    assert records[-1]["summary"]["frames"] == len(loaded.frames)

    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(5)
    replay = lucy_bridge(
        "replay", str(out), "--port", str(receiver.getsockname()[1]), "--speed", "0"
    )
    got = [wire.decode(receiver.recvfrom(2048)[0]) for _ in range(len(loaded.frames))]
    replay.communicate(timeout=30)
    assert [f.sequence for f in got] == [f.sequence for f in loaded.frames]
    receiver.close()


def test_record_killed_with_sigkill_leaves_a_loadable_take(tmp_path):
    out = tmp_path / "killed.take"
    recorder = lucy_bridge(
        "record", "--source", "sim://clap?seed=1&speed=1", "--out", str(out), "--quiet-network"
    )
    try:
        deadline = time.monotonic() + 30
        # The header and its copy take about 10 kB; 40 frames take about 12 kB more.
        while not out.exists() or out.stat().st_size < 30_000:
            assert recorder.poll() is None, recorder.communicate()
            assert time.monotonic() < deadline, "the recorder never got going"
            time.sleep(0.05)
        os.kill(recorder.pid, signal.SIGKILL)
    finally:
        recorder.communicate(timeout=10)
    assert recorder.returncode == -signal.SIGKILL
    loaded = take.load(out)
    assert loaded.header["performers"]["sim"]["format"] == "lucy-live.performer-profile"
    assert len(loaded.frames) >= 40
    assert [f.sequence for f in loaded.frames] == list(range(len(loaded.frames)))


def test_monitor_prints_rates_and_device_status(tmp_path):
    port = free_udp_port()
    studio = tmp_path / "studio.toml"
    studio.write_text(f'[output]\nport = {port}\n[[device]]\nurl = "sim://clap?speed=1"\n')
    bridge = lucy_bridge("run", "--config", str(studio), "--seconds", "5")
    monitor = lucy_bridge("monitor", "--port", str(port), "--seconds", "3", "--interval", "0.9")
    try:
        out, err = monitor.communicate(timeout=30)
    finally:
        bridge.send_signal(signal.SIGINT)  # stops cleanly, as Ctrl-C does
        _, bridge_err = bridge.communicate(timeout=30)
    assert bridge.returncode == 0, bridge_err
    assert "sim0:" in bridge_err and "records" in bridge_err  # the closing summary
    assert monitor.returncode == 0, err
    lines = out.splitlines()
    assert any("frames/s" in line and "sim0: up" in line for line in lines), out


def test_record_a_bvh_capture_as_fast_as_possible(tmp_path):
    clip = REPO.parent / "shared" / "data" / "mocap" / "cmu_mb2" / "13_14.bvh"
    if not clip.exists():
        pytest.skip(f"shared test data not found at {clip} (needs ../shared)")
    out = tmp_path / "clip.take"
    assert (
        cli.main(
            [
                "record",
                "--source",
                f"bvh://{clip}?scale=0.056444&speed=max",
                "--out",
                str(out),
                "--seconds",
                "2",
                "--quiet-network",
            ]
        )
        == 0
    )
    loaded = take.load(out)
    profile = loaded.header["performers"]["bvh"]
    assert profile["format"] == "lucy-live.performer-profile" and profile["source"]
    # A 120 Hz capture on its own clock, every frame in order, covering at least two
    # seconds: the frame that reaches 2 s is the last one.
    times = [(f.capture_time_ns - loaded.frames[0].capture_time_ns) / 1e9 for f in loaded.frames]
    assert times[-1] >= 2.0 > times[-2]
    assert len(loaded.frames) in (241, 242)  # the clip's rate is 120.0005 Hz, not 120
    assert [f.sequence for f in loaded.frames] == list(range(len(loaded.frames)))


LENS = """
[lens]
sensor_width_mm = 9.6
zoom_range = { minimum = 1365, maximum = 4095 }
focus_range = { minimum = 1365, maximum = 4095, inverted = false }
focal_length = { name = "focal_length", rows = [[0.0, 4.5], [1.0, 90.0]] }
focus_distance = { name = "focus_distance", rows = [[0.0, 0.5], [1.0, 100.0]] }
"""


def test_record_an_emulated_studio_carries_performer_and_lens_in_the_header(tmp_path):
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f"[output]\nport = {free_udp_port()}\nrate_hz = 60\n"
        f'[[device]]\nname = "glove"\nurl = "glove5dt://{tmp_path}/run/glove"\n'
        'emulate = { motion = "sim://clap?seed=4&speed=1", points = "hand.R" }\n'
        f'[[device]]\nname = "camera"\nurl = "freed+udp://127.0.0.1:{free_udp_port()}"\n'
        'emulate = { motion = "sim://camera?seed=4&speed=1" }\n' + LENS
    )
    out = tmp_path / "studio.take"
    assert (
        cli.main(
            [
                "record",
                "--config",
                str(studio),
                "--emulate",
                "--out",
                str(out),
                "--seconds",
                "1",
                "--quiet-network",
            ]
        )
        == 0
    )
    loaded = take.load(out)
    # An emulated studio stands for hardware: no performer calibration in "performers"
    # (the add-on asks for a saved profile), but the driving motions as ground truth.
    assert loaded.header["performers"] == {}
    emulation = loaded.header["emulation"]
    assert emulation["camera"] == {"motion": "sim://camera?seed=4&speed=1"}
    assert emulation["glove"]["performer"]["format"] == "lucy-live.performer-profile"
    assert loaded.header["lens"]["sensor_width_mm"] == 9.6
    # The add-on reads it back as its lens calibration (the consumer of this header key).
    from lucy_live.addon.core.lens import LensCalibration

    lens = LensCalibration.from_header(loaded.header)
    assert lens.sensor_width_mm == 9.6 and lens.zoom_range.maximum == 4095
    last = loaded.frames[-1]
    assert last.strain_status == wire.STATUS_OK and last.camera.status == wire.STATUS_OK
    assert not (tmp_path / "run" / "glove").exists()  # the emulator unplugged on exit


def test_lens_table_is_checked(tmp_path, capsys):
    studio = tmp_path / "studio.toml"
    studio.write_text('[[device]]\nurl = "sim://clap"\n' + LENS.replace("sensor_width_mm", "w"))
    assert cli.main(["run", "--config", str(studio)]) == 2
    assert "studio.toml: lens.w: unknown key" in capsys.readouterr().err


def test_emulated_transmitter_sits_where_the_config_puts_it(tmp_path):
    # A transmitter moved and turned in the config: emulator and reader agree on it, so
    # the studio positions are the performer's own.
    points = "\n".join(f'{i + 1} = "{name}"' for i, name in enumerate(BODY_POINTS))
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f'[output]\nport = {free_udp_port()}\n[[device]]\nname = "flock"\n'
        f'url = "flock://{tmp_path}/flock?birds=7&scale=72&reset=0"\n'
        'transmitter = { position = [30, -20, 90], euler_deg = [90, 0, 180], units = "cm" }\n'
        'emulate = { motion = "sim://clap?seed=2&speed=max" }\n'
        f"[device.points]\n{points}\n"
    )
    out = tmp_path / "moved.take"
    assert (
        cli.main(
            [
                "record",
                "--config",
                str(studio),
                "--emulate",
                "--out",
                str(out),
                "--seconds",
                "0.5",
                "--quiet-network",
            ]
        )
        == 0
    )
    frames = [f for f in take.load(out).frames if (f.status == wire.STATUS_OK).all()]
    assert frames
    from lucy_live.bridge.motion import open_motion

    # At speed=max the emulator runs far ahead of the clock: sample its whole possible run.
    truth = open_motion("sim://clap?seed=2&speed=max").sample(np.arange(0, 20000) / 100.0)
    for frame in frames[:: max(1, len(frames) // 20)]:
        error = np.linalg.norm(truth.positions - frame.positions, axis=2).min(axis=0)
        assert (error < 0.0004).all(), error  # 72 in / 8192 per axis, times sqrt(3)


def test_profile_writes_a_performer_profile_the_addon_loads(tmp_path):
    from lucy_live.addon.core.profile import PerformerProfile

    out = tmp_path / "profiles" / "performer.json"
    assert cli.main(["profile", "sim://clap?height=1.62&seed=2", "--out", str(out)]) == 0
    profile = PerformerProfile.load(out)
    assert profile.height == pytest.approx(1.62)


def test_profile_refuses_the_camera_operator(tmp_path, capsys):
    assert cli.main(["profile", "sim://camera", "--out", str(tmp_path / "p.json")]) == 2
    assert "not from the camera operator" in capsys.readouterr().err


def test_a_device_that_cannot_be_opened_is_reported_at_once_and_fails_the_run(tmp_path):
    # The issue: a missing port recorded a take of all-lost frames and exited 0, the
    # error only in the final summary, cut at 200 characters.
    missing = tmp_path / "no" / "such" / ("ttyUSB" + "9" * 250)
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f"""
[output]
port = {free_udp_port()}
rate_hz = 50
clock = "performer"
[[device]]
name = "performer"
url = "sim://clap?speed=1"
[[device]]
name = "strain"
url = "adc://{missing}?channels=9"
"""
    )
    process = lucy_bridge(
        "record", "--config", str(studio), "--out", str(tmp_path / "t.take"), "--seconds", "1"
    )
    _, err = process.communicate(timeout=60)
    assert process.returncode == 1, err
    lines = err.splitlines()
    first = next(i for i, line in enumerate(lines) if "(retrying)" in line)
    assert lines[first].startswith("lucy-bridge: strain: ") and str(missing) in lines[first]
    summary = next(i for i, line in enumerate(lines) if line.endswith(" frames"))
    assert first < summary  # reported while running, not only at the end
    assert any("strain never delivered a record" in line and str(missing) in line for line in lines)
    assert "Traceback" not in err


def test_emulate_motion_replaces_the_performer_of_every_emulated_device(tmp_path, capsys):
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f"[output]\nport = {free_udp_port()}\nrate_hz = 60\n"
        f'[[device]]\nname = "glove"\nurl = "glove5dt://{tmp_path}/run/glove"\n'
        'emulate = { motion = "sim://clap?seed=4&speed=1", points = "hand.R" }\n'
        f'[[device]]\nname = "camera"\nurl = "freed+udp://127.0.0.1:{free_udp_port()}"\n'
        'emulate = { motion = "sim://camera?seed=4&speed=1" }\n'
    )
    out = tmp_path / "calibration.take"
    motion = "sim://calibration?height=1.8&seed=2&speed=1&mount=points"
    args = ["record", "--config", str(studio), "--out", str(out), "--quiet-network"]
    assert cli.main([*args, "--emulate", "--emulate-motion", motion, "--seconds", "0.5"]) == 0
    emulation = take.load(out).header["emulation"]
    assert emulation["glove"]["motion"] == motion
    assert emulation["glove"]["performer"]["height"] == 1.8
    assert emulation["camera"]["motion"] == "sim://camera?seed=4&speed=1"
    # Without --emulate, or with the camera as the performer: a clear error.
    assert cli.main([*args[:-2], str(tmp_path / "b.take"), "--emulate-motion", motion]) == 2
    assert "--emulate-motion needs --emulate" in capsys.readouterr().err
    camera = ["--emulate", "--emulate-motion", "sim://camera?seed=1"]
    assert cli.main([*args[:-2], str(tmp_path / "c.take"), *camera]) == 2
    assert "expected a performer" in capsys.readouterr().err


def _record_in(folder: Path, *flags: str) -> None:
    """``lucy-bridge record`` of a speed=max performer into ``folder`` (in-process)."""
    argv = ["record", "--source", "sim://clap?seed=5&speed=max", "--seconds", "0.5"]
    argv += ["--quiet-network", "--out", str(folder), *flags]
    assert cli.main(argv) == 0


def test_a_take_is_named_by_slate_and_timecode_and_holds_its_start(tmp_path):
    _record_in(
        tmp_path,
        "--slate",
        "scene-4",
        "--timecode-rate",
        "29.97",
        "--timecode-start",
        "01:00:00;00",
    )
    _record_in(  # the same frame again: a second take beside it, never over it
        tmp_path,
        "--slate",
        "scene-4",
        "--timecode-rate",
        "29.97",
        "--timecode-start",
        "01:00:00;00",
    )
    names = sorted(p.name for p in tmp_path.iterdir())
    # ';' (drop-frame) and ':' are not safe in file names: both become '-'.
    assert names == ["scene-4_01-00-00-00.take", "scene-4_01-00-00-00_2.take"]
    loaded = take.load(tmp_path / names[0])
    assert loaded.header["timecode"] == {
        "rate": "29.97df",
        "source": "free-run",
        "start": "01:00:00;00",
    }
    # The start is found without decoding a frame: the first frame's "timecode" event.
    header_only = take.load(tmp_path / names[0], decode_frames=False)
    assert header_only.header["timecode"]["start"] == "01:00:00;00"
    (event,) = [e for e in header_only.events if e["event"] == "timecode"]
    assert (event["start"], event["rate"], event["sequence"]) == ("01:00:00;00", "29.97df", 0)


def test_without_out_a_take_goes_to_the_current_folder_as_take_at_its_timecode(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    argv = ["record", "--source", "sim://clap?speed=max", "--seconds", "0.2", "--quiet-network"]
    assert cli.main([*argv, "--timecode-rate", "25", "--timecode-start", "23:59:59:24"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["take_23-59-59-24.take"]


def test_the_timecode_flags_override_the_config(tmp_path):
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f"[output]\nport = {free_udp_port()}\n"
        '[timecode]\nrate = "25"\nsource = "free-run"\nstart = "10:00:00:00"\n'
        '[[device]]\nname = "p"\nurl = "sim://clap?speed=max"\n'
    )
    base = ["record", "--config", str(studio), "--seconds", "0.2", "--quiet-network"]
    assert cli.main([*base, "--out", str(tmp_path)]) == 0
    assert cli.main([*base, "--out", str(tmp_path), "--timecode-rate", "50"]) == 0
    assert cli.main([*base, "--out", str(tmp_path), "--timecode-start", "11:00:00:00"]) == 0
    headers = {p.name: take.load(p).header["timecode"] for p in tmp_path.glob("*.take")}
    assert headers == {
        "take_10-00-00-00.take": {"rate": "25", "source": "free-run", "start": "10:00:00:00"},
        # A rate alone reads the config's start again at it.
        "take_10-00-00-00_2.take": {"rate": "50", "source": "free-run", "start": "10:00:00:00"},
        "take_11-00-00-00.take": {"rate": "25", "source": "free-run", "start": "11:00:00:00"},
    }


def test_a_time_of_day_take_is_named_at_the_time_of_day(tmp_path, monkeypatch):
    monkeypatch.setenv("TZ", "UTC0")
    time.tzset()
    try:
        before = time.time_ns()
        out = tmp_path
        argv = ["record", "--source", "sim://clap?speed=1", "--seconds", "0.1"]
        assert cli.main([*argv, "--quiet-network", "--out", str(out), "--timecode-rate", "24"]) == 0
        after = time.time_ns()
    finally:
        monkeypatch.undo()
        time.tzset()
    (path,) = tmp_path.iterdir()
    loaded = take.load(path)
    assert loaded.header["timecode"]["source"] == "time-of-day"
    start = Timecode.parse(loaded.header["timecode"]["start"], "24")
    low, high = (Timecode.from_unix_ns(t, "24") for t in (before, after))
    # The name is the timecode the take opened at, the header's the first frame's.
    named = Timecode.parse(path.stem.removeprefix("take_").replace("-", ":"), "24")
    assert low <= named <= start <= high or high.frame < low.frame  # (midnight between)


def _dump_take(path: Path, encode, timecode_from: int | None = 0) -> Path:
    """Five frames at 30 Hz; from frame ``timecode_from`` on (None: never) each has its
    studio time and the 29.97 DF timecode across the 10:01:00 drop."""
    start = Timecode.parse("10:00:59;28", Rate.FPS_29_97_DF)
    with take.TakeWriter(path, {"studio": {}}) as writer:
        for i in range(5):
            frame = wire.Frame(sequence=i, capture_time_ns=10**9 + i * 33_366_700)
            frame.status[:2] = wire.STATUS_OK
            if timecode_from is not None and i >= timecode_from:
                frame.timecode = start + i
                frame.studio_time_ns = 1_798_102_859_000_000_000 + i * 33_366_700
            frame.performer = 1
            writer.append_frame(encode(frame))
    return path


def _dump(argv, capsys) -> list[str]:
    assert cli.main(["dump", *argv]) == 0
    return capsys.readouterr().out.splitlines()


def test_every_recorded_frame_carries_the_bridges_timecode_on_the_wire(tmp_path, capsys):
    """The studio clock, wire v2 and the take end to end: a speed=max performance recorded
    from 01:00:00;00 at 29.97 drop-frame dumps with a timecode on every frame, counted
    from the start by the performance's own time (``floor(seconds * 30000 / 1001)``)."""
    _record_in(tmp_path, "--timecode-rate", "29.97df", "--timecode-start", "01:00:00;00")
    capsys.readouterr()
    (path,) = tmp_path.iterdir()
    records = [json.loads(line) for line in _dump([str(path), "--json"], capsys)]
    frames, summary = records[1:-1], records[-1]["summary"]
    start = Timecode.parse("01:00:00;00", Rate.FPS_29_97_DF)
    first_ns = frames[0]["capture_time_ns"]
    for frame in frames:
        elapsed_ns = frame["capture_time_ns"] - first_ns
        expected = start + (elapsed_ns * 30000) // (1001 * 1_000_000_000)
        assert frame["timecode"] == str(expected), frame["sequence"]
        assert frame["studio_time_ns"] is not None and frame["performer"] == 0
    assert summary["timecode_start"] == "01:00:00;00"
    assert summary["timecode_end"] == frames[-1]["timecode"]
    assert summary["timecode_rate"] == "29.97df"
    assert len({f["timecode"] for f in frames}) > 10  # half a second: about 15 labels


def test_dump_json_shows_timecodes_studio_times_and_performers(tmp_path, capsys):
    path = _dump_take(tmp_path / "v2.take", wire.encode, timecode_from=1)
    records = [json.loads(line) for line in _dump([str(path), "--json"], capsys)]
    frames = records[1:-1]
    assert [f["timecode"] for f in frames] == [
        None,
        "10:00:59;29",
        "10:01:00;02",  # ;00 and ;01 do not exist at 29.97 DF
        "10:01:00;03",
        "10:01:00;04",
    ]
    assert frames[0]["studio_time_ns"] is None
    assert frames[2]["studio_time_ns"] == 1_798_102_859_000_000_000 + 2 * 33_366_700
    assert {f["performer"] for f in frames} == {1}
    summary = records[-1]["summary"]
    assert summary["timecode_start"] == "10:00:59;29" and summary["timecode_end"] == "10:01:00;04"
    assert summary["timecode_rate"] == "29.97df" and summary["frames"] == 5


def test_dump_json_of_a_take_recorded_before_v2(tmp_path, capsys):
    """v1 datagrams (packed by hand): every frame dumps, with no timecode, no studio
    time, performer 0, and the summary says there is no timecode."""
    path = _dump_take(tmp_path / "v1.take", encode_v1)
    assert all(d[4] == 1 for d in take.load(path).datagrams)
    records = [json.loads(line) for line in _dump([str(path), "--json"], capsys)]
    frames = records[1:-1]
    assert [f["sequence"] for f in frames] == list(range(5))
    assert {(f["timecode"], f["studio_time_ns"], f["performer"]) for f in frames} == {
        (None, None, 0)
    }
    assert set(frames[0]["points"]) == {BODY_POINTS[0], BODY_POINTS[1]}
    summary = records[-1]["summary"]
    assert (summary["timecode_start"], summary["timecode_end"], summary["timecode_rate"]) == (
        None,
        None,
        None,
    )
    assert summary["bad_frames"] == 0 and summary["frames"] == 5


def test_plain_dump_shows_the_timecode_range_in_its_summary_line(tmp_path, capsys):
    lines = _dump([str(_dump_take(tmp_path / "v2.take", wire.encode))], capsys)
    assert len(lines) == 1 + 5 + 1 and lines[0].endswith("frames in wire v2")
    assert "timecode 10:00:59;28" in lines[1] and "performer 1" in lines[1]
    assert "studio 2026-12-24T09:00:59.000000000Z" in lines[1]
    assert lines[-1] == (
        "5 frames, 0.133 s, timecode 10:00:59;28 - 10:01:00;04 at 29.97df, 0 events"
    )
    old = _dump([str(_dump_take(tmp_path / "v1.take", encode_v1, timecode_from=None))], capsys)
    assert old[0].endswith("frames in wire v1")
    assert "timecode -" in old[1] and "studio -" in old[1] and "performer 0" in old[1]
    assert old[-1] == "5 frames, 0.133 s, no timecode, 0 events"


# --- several performers: --source given more than once, dump's frames per performer ----


@pytest.fixture(scope="module")
def cast_take(tmp_path_factory) -> Path:
    """Two virtual performers and the camera operator from --source, in real time."""
    out = tmp_path_factory.mktemp("cast") / "cast.take"
    argv = ["record", "--source", "sim://clap?height=1.6&seed=1", "--source"]
    argv += ["sim://camera?seed=2", "--source", "sim://step?height=1.9&seed=3"]
    argv += ["--seconds", "0.5", "--quiet-network", "--out", str(out)]
    assert cli.main(argv) == 0
    return out


def test_record_with_several_sources_makes_one_performer_per_url(cast_take):
    loaded = take.load(cast_take)
    cast = loaded.header["cast"]
    assert [(c["id"], c["name"], c["devices"]) for c in cast] == [
        (0, "performer0", ["sim0"]),
        (1, "performer1", ["sim2"]),  # the camera (sim1) is the studio's
    ]
    assert [c["profile"]["height"] for c in cast] == pytest.approx([1.6, 1.9])
    performers = [f.performer for f in loaded.frames]
    assert performers == [0, 1] * (len(performers) // 2) and len(performers) >= 40
    assert [f.sequence for f in loaded.frames] == list(range(len(performers)))
    for anna, ben in zip(loaded.frames[::2], loaded.frames[1::2], strict=True):
        assert (anna.capture_time_ns, anna.timecode) == (ben.capture_time_ns, ben.timecode)
        assert anna.camera is not None and anna.camera == ben.camera


def test_dump_counts_the_frames_of_each_performer(cast_take, capsys):
    records = [json.loads(line) for line in _dump([str(cast_take), "--json"], capsys)]
    frames, summary = records[1:-1], records[-1]["summary"]
    half = len(frames) // 2
    assert summary["frames_per_performer"] == {"0": half, "1": half}
    assert [f["performer"] for f in frames[:4]] == [0, 1, 0, 1]
    assert records[0]["header"]["cast"][1]["name"] == "performer1"
    lines = _dump([str(cast_take)], capsys)
    assert lines[1] == "cast: 0 performer0 (sim0; profile), 1 performer1 (sim2; profile)"
    assert "performer 0" in lines[2] and "performer 1" in lines[3]
    assert lines[-1].startswith(
        f"{2 * half} frames (performer 0: {half}, performer 1: {half}), 0.5"
    )


def test_dump_of_a_take_before_the_cast_counts_one_performer(tmp_path, capsys):
    path = _dump_take(tmp_path / "v1.take", encode_v1)
    records = [json.loads(line) for line in _dump([str(path), "--json"], capsys)]
    assert records[-1]["summary"]["frames_per_performer"] == {"0": 5}
    lines = _dump([str(path)], capsys)
    assert not any(line.startswith("cast:") for line in lines)
    # A cast of the wrong shape in a header (from a file) is said so, never a crash.
    odd = tmp_path / "odd.take"
    with take.TakeWriter(odd, {"cast": [{"id": 0, "name": "\x1b[2J", "devices": 3}]}):
        pass
    assert _dump([str(odd)], capsys)[1] == "cast: 0 \\x1b[2J (?)"
    with take.TakeWriter(tmp_path / "odder.take", {"cast": "anna"}):
        pass
    assert _dump([str(tmp_path / "odder.take")], capsys)[1] == "cast: (not a list of performers)"


def test_run_takes_several_sources_and_refuses_speed_max_among_them(capsys):
    # Refused before anything starts (nothing is sent): a speed=max performance runs on
    # its own clock, out of step with the other performer.
    refused = ["run", "--source", "sim://clap", "--source", "sim://clap?speed=max"]
    assert cli.main(refused) == 2
    assert (
        "lucy-bridge run: --source sim://clap --source sim://clap?speed=max: device[1].url: "
        "sim://clap?speed=max: speed=max runs the performance on its own clock"
    ) in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:  # a config or sources, not both
        cli.main(["run", "--config", "x.toml", "--source", "sim://clap"])
    assert exit_info.value.code == 2
    assert "not allowed with argument --config" in capsys.readouterr().err
