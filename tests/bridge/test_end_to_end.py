"""The real path: emulators on ptys (and UDP), the bridge reading them with pyserial,
frames over UDP to a receiver that decodes them and compares with the poses the
emulators were driven by, within each device's resolution."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from lucy_live.bridge import config
from lucy_live.bridge.emulators.base import PoseSource
from lucy_live.bridge.emulators.faults import Faults
from lucy_live.bridge.emulators.pty_link import PtyLink
from lucy_live.bridge.emulators.serial_devices import (
    AdcEmulator,
    FastrakEmulator,
    FlockEmulator,
    FreedSerialEmulator,
    Glove5dtEmulator,
)
from lucy_live.bridge.emulators.udp_devices import FreedUdpEmulator, VmcUdpEmulator
from lucy_live.bridge.motion import open_motion
from lucy_live.bridge.runtime import Bridge
from lucy_live.common import take, wire
from lucy_live.common.body import BODY_POINTS
from lucy_live.common.sequence import SequenceCounter

MOTION = "sim://clap?height=1.7&seed=3&speed=max"
INCH = 0.0254


class Receiver:
    """A UDP socket standing in for Blender: decodes every frame it gets."""

    def __init__(self) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.settimeout(0.05)
        self.port = self.socket.getsockname()[1]
        self.frames: list[wire.Frame] = []
        self.tracker = SequenceCounter()

    def drain(self, seconds: float, until=None) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                data, _ = self.socket.recvfrom(2048)
            except TimeoutError:
                continue
            frame = wire.decode(data)
            self.tracker.classify(frame.sequence, frame.capture_time_ns, frame.sent_time_ns)
            self.frames.append(frame)
            if until is not None and until(self.frames):
                return


class Studio:
    """Emulators in threads + a bridge on a config that points at them."""

    def __init__(self, tmp_path, devices_toml: str, emulators, receiver: Receiver, **bridge_kw):
        self.receiver = receiver
        text = f"[output]\nport = {receiver.port}\nstale_after_s = 1.0\n" + devices_toml
        self.studio = config.loads(text.replace("TMP", str(tmp_path)), "test.toml")
        self.emulators = emulators
        self.stop_emulators = threading.Event()
        self.threads = [
            threading.Thread(target=e.run, args=(self.stop_emulators,), daemon=True)
            for e in emulators
        ]
        self.bridge = Bridge(self.studio, status_port=0, **bridge_kw)

    def run(self, seconds: float, until=None):
        for thread in self.threads:
            thread.start()
        self.bridge.start()
        try:
            self.receiver.drain(seconds, until)
        finally:
            self.bridge.stop()
            self.stop_emulators.set()
            for thread in self.threads:
                thread.join(timeout=3)
            for emulator in self.emulators:
                link = getattr(emulator, "link", None)
                if link is not None:
                    link.close()
        return self.bridge.status()


def truth_for(emulator, motion) -> tuple[np.ndarray, np.ndarray]:
    """Every pose the emulator could have sent: (K, 7, 3) positions, (K, 7, 4) rotations."""
    source = PoseSource(motion, emulator.cycle_rate_hz())
    count = emulator.sample_index + 2
    samples = motion.sample(np.array([source.time_of(k) for k in range(count)]))
    return samples.positions, samples.orientations


def angles_deg(truth: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angle between each quaternion of ``truth`` (K, 4) and ``q`` (4,), in degrees."""
    w = np.abs(truth @ q)
    tw, tx, ty, tz = truth.T
    qw, qx, qy, qz = q
    rx = tw * qx - tx * qw - ty * qz + tz * qy
    ry = tw * qy + tx * qz - ty * qw - tz * qx
    rz = tw * qz - tx * qy + ty * qx - tz * qw
    vector = np.sqrt(rx * rx + ry * ry + rz * rz)
    return np.degrees(2.0 * np.arctan2(vector, w))


def check_points(frames, owners, tolerance_m, tolerance_deg, sample=200):
    """Each OK point of each frame matches one pose its emulator sent: some sample k has
    its position within ``tolerance_m`` and its orientation within ``tolerance_deg``.
    (Points are matched one by one: the newest sample of every device means a frame may
    mix a unit's stations from two consecutive cycles.)"""
    chosen = frames[:: max(1, len(frames) // sample)]
    checked = 0
    for frame in chosen:
        for point, (positions, orientations) in owners.items():
            if frame.status[point] != wire.STATUS_OK:
                continue
            distances = np.linalg.norm(positions[:, point] - frame.positions[point], axis=1)
            angles = angles_deg(orientations[:, point], frame.orientations[point])
            best = int(np.argmin(distances / tolerance_m + angles / tolerance_deg))
            name = BODY_POINTS[point]
            assert distances[best] <= tolerance_m, (name, distances[best], angles[best])
            assert angles[best] <= tolerance_deg, (name, distances[best], angles[best])
            checked += 1
    assert checked >= len(chosen)
    return checked


def test_seven_sensors_on_two_fastrak_units_binary(tmp_path):
    receiver = Receiver()
    motion_a, motion_b = open_motion(MOTION), open_motion(MOTION)
    unit_a = FastrakEmulator(PtyLink(tmp_path / "fastrak-a"), motion_a, [0, 1, 2, 3])
    unit_b = FastrakEmulator(PtyLink(tmp_path / "fastrak-b"), motion_b, [4, 5, 6])
    devices = """
[[device]]
name = "fastrak-a"
url = "fastrak://TMP/fastrak-a?baud=115200&format=binary&stations=1,2,3,4"
points = { 1 = "waist", 2 = "neck", 3 = "head", 4 = "hand.L" }
[[device]]
name = "fastrak-b"
url = "fastrak://TMP/fastrak-b?baud=115200&format=binary&stations=1,2,3"
points = { 1 = "hand.R", 2 = "foot.L", 3 = "foot.R" }
"""
    studio = Studio(tmp_path, devices, [unit_a, unit_b], receiver)
    status = studio.run(1.5)
    frames = [f for f in receiver.frames if (f.status == wire.STATUS_OK).all()]
    assert len(frames) > 50, status
    truth_a, truth_b = truth_for(unit_a, motion_a), truth_for(unit_b, motion_b)
    owners = {p: truth_a for p in (0, 1, 2, 3)} | {p: truth_b for p in (4, 5, 6)}
    check_points(frames, owners, tolerance_m=1e-5, tolerance_deg=0.01)
    assert all(d["errors"] == 0 for d in status["devices"]), status
    assert receiver.tracker.lost == 0
    assert status["latency_median_us"] > 0  # last byte -> sendto, measured live


def test_fastrak_ascii_centimetres_with_euler_angles(tmp_path):
    receiver = Receiver()
    motion = open_motion(MOTION)
    unit = FastrakEmulator(PtyLink(tmp_path / "fastrak"), motion, [0, 3])
    devices = """
[[device]]
url = "fastrak://TMP/fastrak?format=ascii&units=cm&stations=1,2&list=2,4,1"
points = { 1 = "waist", 2 = "hand.L" }
"""
    Studio(tmp_path, devices, [unit], receiver).run(1.0)
    assert len(receiver.frames) > 20
    # 0.01 cm per axis -> half that rounding, times sqrt(3); angles to 0.01 degree.
    check_points(
        receiver.frames,
        {0: truth_for(unit, motion), 3: truth_for(unit, motion)},
        tolerance_m=1e-4,
        tolerance_deg=0.03,
    )


def test_a_fastrak_station_with_no_sensor_is_named_and_the_unit_still_clocks(tmp_path):
    # The issue: stations=1,2,3 on a unit with two sensors left every frame to the
    # fallback clock with no word.
    receiver = Receiver()
    unit = FastrakEmulator(PtyLink(tmp_path / "fastrak"), open_motion(MOTION), [0, 3])
    devices = """
[[device]]
name = "unit"
url = "fastrak://TMP/fastrak?stations=1,2,3"
points = { 1 = "waist", 2 = "hand.L", 3 = "head" }
"""
    studio = Studio(tmp_path, devices, [unit], receiver)
    studio.run(6.0, until=lambda _: any(e["event"] == "warning" for e in studio.bridge.events))
    (warning,) = [e for e in studio.bridge.events if e["event"] == "warning"]
    assert warning["device"] == "unit"
    assert "station(s) 3 sent no record" in warning["error"]
    assert "cycles now end at station 2" in warning["error"]
    assert studio.bridge.runners[0].state.records > 0


class StubbornFastrak(FastrakEmulator):
    """A unit that ignores the output-list command and keeps its default list."""

    def _set_output_list(self, argument: str) -> None:
        pass


def test_a_fastrak_that_did_not_apply_the_output_list_is_reported(tmp_path):
    receiver = Receiver()
    unit = StubbornFastrak(PtyLink(tmp_path / "fastrak"), open_motion(MOTION), [0, 3])
    devices = """
[[device]]
name = "unit"
url = "fastrak://TMP/fastrak?stations=1,2&list=2,11,1"
points = { 1 = "waist", 2 = "hand.L" }
"""
    studio = Studio(tmp_path, devices, [unit], receiver)
    studio.run(6.0, until=lambda _: any(e["event"] == "error" for e in studio.bridge.events))
    errors = [e["error"] for e in studio.bridge.events if e["event"] == "error"]
    assert errors and "no record of format=binary list=2,11,1" in errors[0]
    assert "did the unit apply the output list" in errors[0]


@pytest.mark.parametrize("mode", ["position_quaternion", "position_angles"])
def test_flock_of_seven_birds_in_group_mode(tmp_path, mode):
    receiver = Receiver()
    motion = open_motion(MOTION)
    flock_emulator = FlockEmulator(PtyLink(tmp_path / "flock"), motion, list(range(7)))
    devices = f"""
[[device]]
url = "flock://TMP/flock?baud=115200&birds=7&scale=72&mode={mode}&reset=0"
[device.points]
1 = "waist"
2 = "neck"
3 = "head"
4 = "hand.L"
5 = "hand.R"
6 = "foot.L"
7 = "foot.R"
"""
    status = Studio(tmp_path, devices, [flock_emulator], receiver).run(1.5)
    frames = [f for f in receiver.frames if (f.status == wire.STATUS_OK).all()]
    assert len(frames) > 30, status
    # The emulator really was configured by the reader: 72-inch scale, group mode, 7 birds.
    assert flock_emulator.group and flock_emulator.configured == 7
    assert set(flock_emulator.scales.values()) == {72}
    truth = truth_for(flock_emulator, motion)
    resolution = 72 / 8192 * INCH  # 14 bits over +-72 inches, per axis
    check_points(
        frames,
        dict.fromkeys(range(7), truth),
        tolerance_m=np.sqrt(3) * resolution,
        tolerance_deg=0.1,
    )


def test_flock_reset_on_a_pty_without_modem_lines_is_skipped(tmp_path):
    from lucy_live.bridge import registry

    link = PtyLink(tmp_path / "flock")
    try:
        reader = registry.make_reader(f"flock://{tmp_path}/flock?birds=1&reset=1")
        reader.RESET_HIGH_S = reader.RESET_SETTLE_S = 0.01
        reader.connect()
        # A pty has no modem lines (ENOTTY): the reset is skipped, the set-up still goes out.
        assert reader.rts_reset_done is False
        reader.close()
        sent = b""
        deadline = time.monotonic() + 2
        while len(sent) < 6 and time.monotonic() < deadline:
            sent += link.read()
        assert sent == b"]P\x03\x00\x00@"  # position/quaternion, 36 in, stream
    finally:
        link.close()


def test_strain_from_glove_and_adc(tmp_path):
    receiver = Receiver()
    motion_glove, motion_adc = open_motion(MOTION), open_motion(MOTION)
    glove = Glove5dtEmulator(PtyLink(tmp_path / "glove"), motion_glove, [4], hand="hand.R")
    board = AdcEmulator(PtyLink(tmp_path / "adc"), motion_adc, [], channels=4, full_scale=4095)
    devices = """
[[device]]
name = "glove"
url = "glove5dt://TMP/glove"
strain = [4, 5, 6, 7, 7]
[[device]]
name = "adc"
url = "adc://TMP/adc?channels=4&full_scale=4095"
strain = [0, 1, 2, 3]
"""
    status = Studio(tmp_path, devices, [glove, board], receiver).run(1.0)
    # Both devices fill one strain block: use frames once both have delivered.
    frames = [
        f
        for f in receiver.frames
        if f.strain_status == wire.STATUS_OK and f.strain[0:4].any() and f.strain[4:8].any()
    ]
    assert len(frames) > 20, status
    glove_truth = motion_glove.sample(
        np.arange(glove.sample_index + 1) / glove.cycle_rate_hz()
    ).strain
    adc_truth = motion_adc.sample(np.arange(board.sample_index + 1) / board.cycle_rate_hz()).strain
    for frame in frames[:: max(1, len(frames) // 100)]:
        # Right hand from the glove (8 bits), averaged ring+little = the ring_pinky channel.
        error = np.abs(glove_truth[:, 4:8] - frame.strain[4:8]).max(axis=1).min()
        assert error <= 0.5 / 255 + 1e-6
        error = np.abs(adc_truth[:, 0:4] - frame.strain[0:4]).max(axis=1).min()
        assert error <= 0.5 / 4095 + 1e-6


def test_freed_over_udp_and_over_serial(tmp_path):
    receiver = Receiver()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    freed_port = probe.getsockname()[1]
    probe.close()
    camera_udp = open_motion("sim://camera?seed=2&speed=max")
    camera_serial = open_motion("sim://camera?seed=2&speed=max&id=3")
    udp_emulator = FreedUdpEmulator(("127.0.0.1", freed_port), camera_udp, rate_hz=200)
    serial_emulator = FreedSerialEmulator(PtyLink(tmp_path / "freed"), camera_serial, [])
    devices = f"""
[[device]]
name = "camera"
url = "freed+udp://127.0.0.1:{freed_port}"
[[device]]
name = "camera-serial"
url = "freed://TMP/freed?camera=3"
"""
    studio = Studio(tmp_path, devices, [udp_emulator, serial_emulator], receiver)
    status = studio.run(1.0)
    cameras = [f.camera for f in receiver.frames if f.camera and f.camera.status == 0]
    assert len(cameras) > 20, status
    # Both heads feed the frame's one camera block; the camera id says which one spoke.
    truths = {
        1: camera_udp.sample(np.arange(udp_emulator.sample_index + 1) / 200),
        3: camera_serial.sample(np.arange(serial_emulator.sample_index + 1) / 30),
    }
    for camera in cameras[:: max(1, len(cameras) // 100)]:
        truth = truths[camera.camera_id]
        # Pan alone repeats (the operator sweeps back and forth): match all three angles.
        pan_error = np.abs(truth.pan - camera.pan)
        best = int(
            np.argmin(
                pan_error + np.abs(truth.tilt - camera.tilt) + np.abs(truth.roll - camera.roll)
            )
        )
        assert pan_error[best] <= 1 / 32768
        assert abs(truth.tilt[best] - camera.tilt) <= 1 / 32768
        assert camera.zoom == truth.zoom[best] and camera.focus == truth.focus[best]
        assert np.allclose(camera.position, truth.position[best], atol=1 / 64000)
    serial_state = next(d for d in status["devices"] if d["name"] == "camera-serial")
    assert serial_state["records"] > 10 and serial_state["errors"] == 0


def test_vmc_trackers_over_udp(tmp_path):
    receiver = Receiver()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    vmc_port = probe.getsockname()[1]
    probe.close()
    motion = open_motion(MOTION)
    emulator = VmcUdpEmulator(("127.0.0.1", vmc_port), motion, rate_hz=200)
    devices = f"""
[[device]]
url = "vmc+udp://127.0.0.1:{vmc_port}"
[device.points]
{chr(10).join(f'"{name}" = "{name}"' for name in BODY_POINTS)}
"""
    Studio(tmp_path, devices, [emulator], receiver).run(1.0)
    frames = [f for f in receiver.frames if (f.status == wire.STATUS_OK).all()]
    assert len(frames) > 20
    truth = motion.sample(np.arange(emulator.sample_index + 1) / 200)
    owners = dict.fromkeys(range(7), (truth.positions, truth.orientations))
    check_points(frames, owners, tolerance_m=1e-6, tolerance_deg=0.01)  # float32 on the wire


def test_injected_faults_are_counted_and_every_frame_still_matches(tmp_path):
    receiver = Receiver()
    motion = open_motion(MOTION)
    faults = Faults(noise=0.002, drop=0.002, truncate=0.02, seed=5)
    unit = FastrakEmulator(PtyLink(tmp_path / "fastrak"), motion, [0, 1, 2, 3], faults=faults)
    devices = """
[[device]]
url = "fastrak://TMP/fastrak?format=binary&stations=1,2,3,4"
points = { 1 = "waist", 2 = "neck", 3 = "head", 4 = "hand.L" }
"""
    status = Studio(tmp_path, devices, [unit], receiver).run(1.5)
    device = status["devices"][0]
    assert device["errors"] > 0 and device["bytes_skipped"] > 0
    assert faults.injected["truncate"] > 0 and faults.injected["noise"] > 0
    frames = [f for f in receiver.frames if (f.status[:4] == wire.STATUS_OK).all()]
    assert len(frames) > 50
    # Binary records carry no checksum: a record that lost one byte and gained another in
    # between keeps its length and terminator and can slip through: allow a few (5%).
    truth = truth_for(unit, motion)
    bad = 0
    for frame in frames[:: max(1, len(frames) // 300)]:
        distances = np.linalg.norm(truth[0][:, 0] - frame.positions[0], axis=1)
        bad += distances.min() > 1e-5
    assert bad <= max(3, len(frames[:: max(1, len(frames) // 300)]) // 20)


def test_unplugged_device_reconnects_while_the_others_keep_streaming(tmp_path):
    receiver = Receiver()
    motion = open_motion("sim://clap?height=1.7&seed=3&speed=1")
    faults = Faults(vanish_s=0.4, vanish_at_s=0.4)
    unit = FastrakEmulator(PtyLink(tmp_path / "fastrak"), motion, [0, 1], faults=faults)
    board = AdcEmulator(PtyLink(tmp_path / "adc"), open_motion(MOTION.replace("max", "1")), [])
    devices = """
[[device]]
name = "tracker"
url = "fastrak://TMP/fastrak?format=binary&stations=1,2"
points = { 1 = "waist", 2 = "neck" }
[[device]]
name = "adc"
url = "adc://TMP/adc"
"""
    studio = Studio(tmp_path, devices, [unit, board], receiver)
    status = studio.run(3.0)
    tracker = next(d for d in status["devices"] if d["name"] == "tracker")
    assert faults.injected["vanish"] == 1
    assert tracker["connects"] >= 2, status
    statuses = [int(f.status[0]) for f in receiver.frames]
    # OK, then lost while unplugged (frames kept coming from the fallback clock with the
    # ADC still fresh), then OK again after the reconnect.
    first_ok = statuses.index(wire.STATUS_OK)
    first_lost = statuses.index(wire.STATUS_LOST, first_ok)
    assert wire.STATUS_OK in statuses[first_lost:]
    during = [f for f in receiver.frames[first_lost:] if f.status[0] == wire.STATUS_LOST]
    assert any(f.strain_status == wire.STATUS_OK for f in during)


def test_performer_source_recorded_to_a_take(tmp_path):
    receiver = Receiver()
    devices = f"""
[[device]]
name = "performer"
url = "{MOTION}"
"""
    path = tmp_path / "clap.take"
    studio = Studio(tmp_path, devices, [], receiver, take_path=path, seconds=2.0)
    studio.bridge.start()
    assert studio.bridge.wait(20)
    studio.bridge.stop()
    # A speed=max source has no wall-clock last byte: no latency figure is made up.
    assert studio.bridge.status()["latency_median_us"] is None
    loaded = take.load(path)
    assert loaded.header["performers"]["performer"]["format"] == "lucy-live.performer-profile"
    assert loaded.header["studio"]["device"][0]["url"] == MOTION
    frames = loaded.frames
    assert 2.0 * 60 <= len(frames) <= 2.0 * 60 + 2  # 60 Hz performer, 2 s of its time
    assert [f.sequence for f in frames] == list(range(len(frames)))
    spacing = np.diff([f.capture_time_ns for f in frames])
    assert np.allclose(spacing, 1e9 / 60, atol=1)  # the performance's own clock
    motion = open_motion(MOTION)
    truth = motion.sample(np.arange(len(frames)) / 60.0)
    positions = np.array([f.positions for f in frames])
    assert np.allclose(positions, truth.positions, atol=1e-6)


def test_seven_sensors_on_one_liberty(tmp_path):
    from lucy_live.bridge.emulators.serial_devices import LibertyEmulator

    receiver = Receiver()
    motion = open_motion(MOTION)
    unit = LibertyEmulator(PtyLink(tmp_path / "liberty"), motion, list(range(7)))
    points = "\n".join(f'{i + 1} = "{name}"' for i, name in enumerate(BODY_POINTS))
    devices = f"""
[[device]]
url = "liberty://TMP/liberty?stations=1,2,3,4,5,6,7&list=2,7,8"
[device.points]
{points}
"""
    status = Studio(tmp_path, devices, [unit], receiver).run(1.0)
    assert unit.binary and unit.items == (2, 7, 8)  # set up by the reader's F1 and O*
    frames = [f for f in receiver.frames if (f.status == wire.STATUS_OK).all()]
    assert len(frames) > 30, status
    check_points(
        frames,
        dict.fromkeys(range(7), truth_for(unit, motion)),
        tolerance_m=1e-5,
        tolerance_deg=0.01,
    )


@pytest.mark.parametrize("mapped", ["explicitly", "by default"])
def test_vmc_humanoid_bones_by_forward_kinematics(tmp_path, mapped):
    receiver = Receiver()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    vmc_port = probe.getsockname()[1]
    probe.close()
    motion = open_motion(MOTION)
    emulator = VmcUdpEmulator(("127.0.0.1", vmc_port), motion, rate_hz=200, bones=True)
    devices = f"""
[[device]]
url = "vmc+udp://127.0.0.1:{vmc_port}"
points = {{ Hips = "waist", Neck = "neck", Head = "head", LeftHand = "hand.L", RightHand = "hand.R", LeftFoot = "foot.L", RightFoot = "foot.R" }}
"""  # noqa: E501
    if mapped == "by default":  # a bone-only sender needs no points table
        devices = devices.split("points =")[0]
    Studio(tmp_path, devices, [emulator], receiver).run(1.0)
    frames = [f for f in receiver.frames if (f.status == wire.STATUS_OK).all()]
    assert len(frames) > 20
    truth = motion.sample(np.arange(emulator.sample_index + 1) / 200)
    owners = dict.fromkeys(range(7), (truth.positions, truth.orientations))
    check_points(frames, owners, tolerance_m=1e-5, tolerance_deg=0.01)


def test_frames_to_a_multicast_group(tmp_path):
    import struct

    group = "239.255.76.67"
    receiver = Receiver()
    port = receiver.port
    receiver.socket.close()
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("", port))
    try:
        membership = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton("0.0.0.0"))
        listener.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
    except OSError as error:
        listener.close()
        pytest.skip(f"this machine cannot join multicast groups: {error}")
    listener.settimeout(0.05)
    receiver.socket = listener
    devices = f'[[device]]\nurl = "{MOTION.replace("max", "1")}"\n'
    studio = Studio(tmp_path, devices, [], receiver)
    studio.studio.address = group
    studio.bridge = Bridge(studio.studio, status_port=0)
    studio.run(0.6)
    assert len(receiver.frames) > 10
    assert all((f.status == wire.STATUS_OK).all() for f in receiver.frames[1:])


def test_bvh_capture_through_a_flock_emulator(tmp_path):
    """A real CMU capture (``../shared/data``) drives a Flock; the bridge reads it back."""
    from pathlib import Path

    clip = Path(__file__).resolve().parents[3] / "shared" / "data" / "mocap" / "cmu_mb2"
    clip = clip / "13_14.bvh"
    if not clip.exists():
        pytest.skip(f"shared test data not found at {clip} (needs ../shared)")
    receiver = Receiver()
    motion = open_motion(f"bvh://{clip}?scale=0.056444&speed=max")
    birds = FlockEmulator(PtyLink(tmp_path / "flock"), motion, list(range(7)))
    points = "\n".join(f'{i + 1} = "{name}"' for i, name in enumerate(BODY_POINTS))
    devices = f"""
[[device]]
url = "flock://TMP/flock?birds=7&scale=72&reset=0"
[device.points]
{points}
"""
    Studio(tmp_path, devices, [birds], receiver).run(1.0)
    frames = [f for f in receiver.frames if (f.status == wire.STATUS_OK).all()]
    assert len(frames) > 30
    resolution = 72 / 8192 * INCH
    check_points(
        frames,
        dict.fromkeys(range(7), truth_for(birds, motion)),
        tolerance_m=np.sqrt(3) * resolution,
        tolerance_deg=0.1,
    )


def test_flock_with_injected_faults_resyncs_on_the_phasing_bit(tmp_path):
    receiver = Receiver()
    motion = open_motion(MOTION)
    faults = Faults(noise=0.002, drop=0.002, truncate=0.02, seed=11)
    birds = FlockEmulator(PtyLink(tmp_path / "flock"), motion, list(range(7)), faults=faults)
    points = "\n".join(f'{i + 1} = "{name}"' for i, name in enumerate(BODY_POINTS))
    devices = f"""
[[device]]
url = "flock://TMP/flock?birds=7&scale=72&reset=0"
[device.points]
{points}
"""
    status = Studio(tmp_path, devices, [birds], receiver).run(1.5)
    device = status["devices"][0]
    assert device["errors"] > 0 and device["records"] > 500, status
    assert faults.injected["truncate"] > 0 and faults.injected["drop"] > 0
    truth = truth_for(birds, motion)
    resolution = np.sqrt(3) * 72 / 8192 * INCH
    frames = [f for f in receiver.frames if (f.status == wire.STATUS_OK).all()]
    # The Flock sends no checksum: a record that lost one byte and gained another keeps
    # its length and its phasing bits, and if its words stay physically plausible it cannot
    # be told from a good one. At these rates that is about 1% of frames; allow 5%.
    bad = 0
    chosen = frames[:: max(1, len(frames) // 300)]
    for frame in chosen:
        distances = np.linalg.norm(truth[0] - frame.positions, axis=2).min(axis=0)
        bad += int((distances > resolution).any())
    assert bad <= max(3, len(chosen) // 20), (bad, len(chosen))
