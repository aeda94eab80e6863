"""`lucy live` never fails silently: a recording with no profile records (a take needs
none), a recording the disk refuses says so at once and ends the run on time with a
non-zero exit (the take it wrote stays readable), and a --source it cannot receive on
is one line naming it.

The stream is real UDP: a take recorded by the bridge's own command, sent again frame by
frame at its own pace with this machine's clocks (no bridge status: nobody announces a
profile, as with real devices). The full disk is a file-size limit (RLIMIT_FSIZE, set on
the running `lucy live` with prlimit): the kernel refuses the writes past it as a full
disk does (a short write, then EFBIG), without root."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time

import pytest

from ...conftest import REPO

pytestmark = pytest.mark.blender

SECONDS = 4


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def clap(tmp_path_factory):
    """A 7 s clap take (the bridge's `record`) and the performer's profile."""
    folder = tmp_path_factory.mktemp("silent-live")
    body = folder / "clap.take"
    url = "sim://clap?seed=5&speed=max"
    bridge = [sys.executable, "-m", "lucy_live.bridge"]
    argv = [*bridge, "record", "--quiet-network", "--source", url, "--seconds", "7"]
    done = subprocess.run([*argv, "--out", str(body)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    profile = folder / "clap.json"
    done = subprocess.run(
        [*bridge, "profile", url, "--out", str(profile)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return body, profile


class Replay(threading.Thread):
    """Sends the take's frames to ``port`` at their own pace, stamped now (free: no
    timecode), until stopped or the take ends."""

    def __init__(self, ext_module, take_path, port: int) -> None:
        super().__init__(daemon=True)
        take = ext_module("common.take")
        self.wire = ext_module("common.wire")
        self.frames = take.load(take_path).frames
        self.port = port
        self.sent = 0
        self.stop = threading.Event()

    def run(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            t0 = self.frames[0].capture_time_ns
            start = time.monotonic_ns()
            for frame in self.frames:
                due = start + (frame.capture_time_ns - t0)
                while not self.stop.is_set() and time.monotonic_ns() < due:
                    time.sleep(0.002)
                if self.stop.is_set():
                    return
                frame.capture_time_ns = frame.sent_time_ns = time.monotonic_ns()
                frame.studio_time_ns, frame.timecode = time.time_ns(), None
                sock.sendto(self.wire.encode(frame), ("127.0.0.1", self.port))
                self.sent += 1


def _lucy_live(ext_module, clap_take, record, argv, room_bytes=None):
    """`lucy live --record RECORD` on a replayed stream for SECONDS; (result, frames sent,
    wall seconds). ``room_bytes``: once the session listens (its take is created), the
    process may write files of at most the take's size plus that (RLIMIT_FSIZE, set
    from outside with prlimit: Blender's own start-up, which unpacks the extension's
    wheels, is over by then)."""
    import resource

    port = _free_udp_port()
    replay = Replay(ext_module, clap_take, port)
    command = [sys.executable, "-m", "lucy_live.addon.cli", "live"]
    command += ["--source", f"udp://127.0.0.1:{port}", "--seconds", str(SECONDS)]
    command += ["--record", str(record), *argv]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO
    )
    try:
        while not record.exists() and process.poll() is None:
            time.sleep(0.02)  # Blender boots, the session binds the port and records
        if room_bytes is not None:
            limit = record.stat().st_size + room_bytes
            resource.prlimit(process.pid, resource.RLIMIT_FSIZE, (limit, limit))
        began = time.monotonic()
        replay.start()
        out, err = process.communicate(timeout=300)
        wall = time.monotonic() - began
    finally:
        replay.stop.set()
        if process.poll() is None:
            process.kill()
            process.communicate()
    result = subprocess.CompletedProcess(command, process.returncode, out, err)
    return result, replay.sent, wall


def test_record_with_no_profile_records_from_the_first_datagram(ext_module, clap, tmp_path):
    take_module = ext_module("common.take")
    body, _profile = clap
    record, summary = tmp_path / "calibration.take", tmp_path / "live.json"
    result, sent, _wall = _lucy_live(ext_module, body, record, ["--summary", str(summary)])
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr + result.stdout
    live = json.loads(summary.read_text())
    assert live["applied"] == 0 and live["recorded"] == str(record)
    # No pose was shown (no profile): said, not silent.
    assert "WARNING: live: no pose applied: no profile for performer 0" in result.stdout
    loaded = take_module.load(record)
    # Every datagram the session heard is in the take (but one that came as it closed).
    assert loaded.report.frames == live["recorded_frames"] > 100
    assert live["received"] - 2 <= live["recorded_frames"] <= live["received"] <= sent
    assert loaded.header["cast"][0]["profile"] is None


def test_a_recording_the_disk_refuses_says_so_and_fails_the_run(ext_module, clap, tmp_path):
    take_module = ext_module("common.take")
    body, profile = clap
    record, summary = tmp_path / "full.take", tmp_path / "live.json"
    argv = ["--summary", str(summary), "--profile", str(profile)]
    result, sent, wall = _lucy_live(ext_module, body, record, argv, room_bytes=30_000)
    assert result.returncode == 1, result.stderr[-3000:]
    assert "Traceback" not in result.stderr + result.stdout
    # At once: the ERROR line comes before the run's summary line.
    out = result.stdout
    told = out.index(f"ERROR: recording {record}: File too large: the recording stopped")
    assert told < out.index("INFO: live: ")
    # The last line says what was lost, naming the take; exit 1.
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith(f"lucy live: error: --record {record}: ") and "not written" in last
    live = json.loads(summary.read_text())
    assert live["recording_error"] and live["last_error"] == live["recording_error"]
    # The session kept streaming live to the end, on time.
    # (50 frames a second sent; the failure comes within the first two seconds.)
    assert live["frames_per_s"][-1] >= 40 and live["received"] >= 0.8 * SECONDS * 50
    assert live["applied"] >= 0.8 * SECONDS * 30 and live["received"] <= sent
    assert wall < SECONDS + 20
    # What was written stays readable, to its last whole frame.
    loaded = take_module.load(record)
    assert loaded.report.truncated_bytes == 0 and loaded.report.corrupt_records == 0
    assert 10 < loaded.report.frames == live["recorded_frames"] < live["received"]
    dump = subprocess.run(
        [sys.executable, "-m", "lucy_live.bridge", "dump", str(record)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert dump.returncode == 0, dump.stderr


@pytest.mark.parametrize(
    ("source", "why"),
    [
        ("udp://nosuchhost.invalid:47474", "Name or service not known"),
        ("udp://192.0.2.1:47474", "Cannot assign requested address"),  # not this machine's
        ("busy", "Address already in use"),
    ],
)
def test_a_source_it_cannot_receive_on_is_one_line_naming_it(source, why):
    from ...conftest import run_lucy

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind(("127.0.0.1", 0))
        if source == "busy":
            source = f"udp://127.0.0.1:{holder.getsockname()[1]}"
        result = run_lucy("live", "--source", source, "--seconds", "1", timeout=120)
    assert result.returncode == 1
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith(f"lucy live: error: --source {source}: ") and why in line, line
    assert "None" not in line


def test_a_profile_the_bridge_announces_after_the_recording_began_is_in_the_take(
    ext_module, built_rig_file, tmp_path
):
    """The recording starts before the bridge's status is heard; the virtual performer's
    profile it then announces goes into the take (a 'profile' event): `lucy bake` of the
    take needs no --profile."""
    from ...conftest import run_lucy

    port = _free_udp_port()
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        '[[device]]\nname = "performer"\nurl = "sim://calisthenics?height=1.70&seed=1"\n'
    )
    bridge = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    record = tmp_path / "live.take"
    try:
        result = run_lucy(
            "live",
            "--source",
            f"udp://127.0.0.1:{port}",
            "--rig",
            str(built_rig_file),
            "--seconds",
            "3",
            "--record",
            str(record),
            timeout=300,
        )
    finally:
        bridge.terminate()
        bridge.communicate(timeout=60)
    assert result.returncode == 0, result.stderr[-3000:]
    loaded = ext_module("common.take").load(record)
    (member,) = loaded.header["cast"]
    assert member["profile"] is not None
    # (Heard after the recording began: the profile came as an event, not in the header.)
    assert [e["event"] for e in loaded.events] == ["profile"]
    profile = ext_module("addon.core.profile").PerformerProfile.from_dict(member["profile"])
    assert profile.height == pytest.approx(1.70, abs=0.05)


@pytest.mark.parametrize(
    ("option", "why"),
    [
        (["--control", "udp://nosuchhost.invalid:47476"], "--control udp://nosuchhost.invalid"),
        (["--rig", "/nonexistent/lucy.blend"], "--rig /nonexistent/lucy.blend: no such"),
    ],
)
def test_a_control_host_or_rig_it_cannot_use_is_one_line_naming_it(option, why):
    """An unknown --control host used to run the whole session, every send failing
    uncounted on screen; a missing --rig printed Blender's own error twice."""
    from ...conftest import run_lucy

    source = f"udp://127.0.0.1:{_free_udp_port()}"
    result = run_lucy("live", "--source", source, "--seconds", "1", *option)
    assert result.returncode == 2, result.stdout[-2000:]
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("lucy live: error: ") and why in line, line
    assert "INFO: live:" not in result.stdout
