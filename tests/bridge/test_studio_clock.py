"""The studio clock (bridge/studio_clock.py): monotonic capture time -> studio time (ns
since the Unix epoch) -> timecode, at every rate; time of day in the system's local time
(real time zones set through TZ); free-run across a minute and midnight; a speed=max
performer counting its own time; real frames of a bridge on an emulated FASTRAK."""

from __future__ import annotations

import calendar
import threading
import time
from fractions import Fraction

import pytest

from lucy_live.bridge import config
from lucy_live.bridge.emulators.pty_link import PtyLink
from lucy_live.bridge.emulators.serial_devices import FastrakEmulator
from lucy_live.bridge.motion import open_motion
from lucy_live.bridge.runtime import Bridge
from lucy_live.bridge.studio_clock import (
    FREE_RUN,
    REMEASURE_NS,
    TIME_OF_DAY,
    ClockOffset,
    StudioClock,
    TimecodeConfig,
    free_run,
    local_time_of_day_ns,
    rate_for_hz,
)
from lucy_live.common.timecode import NS_PER_DAY, NS_PER_SECOND, Rate, Timecode

from ..ports import free_udp_port

SECOND = NS_PER_SECOND


@pytest.fixture
def zone(monkeypatch):
    """Set the process's time zone (a POSIX TZ string) for the test, then restore it."""

    def set_zone(tz: str) -> None:
        monkeypatch.setenv("TZ", tz)
        time.tzset()

    yield set_zone
    monkeypatch.undo()
    time.tzset()


def unix_ns(year, month, day, hh, mm, ss, ns=0) -> int:
    """A UTC civil time as ns since the Unix epoch (calendar.timegm: no time zone)."""
    return calendar.timegm((year, month, day, hh, mm, ss, 0, 0, 0)) * SECOND + ns


def test_the_offset_is_measured_with_the_tightest_of_paired_reads_and_its_bound_holds():
    offset = ClockOffset(pairs=5)
    assert 0 <= offset.error_ns < 1_000_000  # half a pair's width: well under a millisecond
    for _ in range(20):
        before = time.monotonic_ns()
        realtime = time.time_ns()
        after = time.monotonic_ns()
        # The realtime read lies between the two monotonic reads: so must the offset's.
        assert before + offset.offset_ns - offset.error_ns <= realtime + (after - before)
        assert realtime <= after + offset.offset_ns + offset.error_ns + (after - before)


def test_the_offset_is_measured_again_after_a_second_of_capture_time():
    clock = StudioClock(TimecodeConfig(Rate.FPS_25))
    first = clock.offset.measurements
    base = clock.offset.measured_at_ns
    clock.studio_ns(base + REMEASURE_NS // 2)
    assert clock.offset.measurements == first
    clock.studio_ns(base + REMEASURE_NS)
    assert clock.offset.measurements == first + 1


def test_monotonic_now_maps_to_realtime_now(zone):
    zone("UTC0")
    clock = StudioClock(TimecodeConfig(Rate.FPS_30))
    before = time.time_ns()
    studio_ns, timecode = clock.stamp(time.monotonic_ns())
    after = time.time_ns()
    bound = clock.offset.error_ns + 1_000_000  # and scheduling between the reads
    assert before - bound <= studio_ns <= after + bound
    assert timecode == Timecode.from_unix_ns(studio_ns, Rate.FPS_30)


@pytest.mark.parametrize("rate", list(Rate), ids=str)
def test_time_of_day_at_every_rate_is_the_frame_containing_the_local_time_of_day(rate, zone):
    zone("UTC0")
    clock = StudioClock(TimecodeConfig(rate))
    instant = unix_ns(2026, 12, 23, 14, 30, 15, 500_000_000)
    label = clock.timecode(0, instant)
    of_day = (14 * 3600 + 30 * 60 + 15) * SECOND + 500_000_000
    # The frame containing it at the exact rate: whole frames elapsed since midnight.
    frames = Fraction(of_day, SECOND) * rate.fps
    assert label.frame == int(frames)
    assert label.start_ns() <= of_day < (label + 1).start_ns()
    if rate.fps.denominator == 1:  # an integer rate's label is the wall clock itself
        assert str(label)[:8] == "14:30:15"
        assert label.fields[3] == rate.nominal // 2


def test_time_of_day_is_local_time_a_house_clock_shows(zone):
    instant = unix_ns(2026, 12, 23, 10, 0, 0)
    clock = StudioClock(TimecodeConfig(Rate.FPS_25))
    zone("UTC0")
    assert str(clock.timecode(0, instant)) == "10:00:00:00"
    zone("LLT-2")  # two hours east of Greenwich
    assert str(clock.timecode(0, instant)) == "12:00:00:00"
    zone("WST+5")  # five hours west: 05:00 local
    assert str(clock.timecode(0, instant)) == "05:00:00:00"


def test_time_of_day_follows_daylight_saving_time(zone):
    zone("CET-1CEST,M3.5.0,M10.5.0/3")  # Central Europe: +1 h in winter, +2 h in summer
    clock = StudioClock(TimecodeConfig(Rate.FPS_24))
    assert str(clock.timecode(0, unix_ns(2026, 1, 15, 12, 0, 0))) == "13:00:00:00"
    assert str(clock.timecode(0, unix_ns(2026, 7, 15, 12, 0, 0))) == "14:00:00:00"
    assert local_time_of_day_ns(unix_ns(2026, 7, 15, 12, 0, 0)) % NS_PER_DAY == 14 * 3600 * SECOND


def test_time_of_day_wraps_at_local_midnight(zone):
    zone("LLT-1")
    clock = StudioClock(TimecodeConfig(Rate.FPS_30))
    midnight = unix_ns(2026, 12, 23, 23, 0, 0)  # 00:00 local
    assert str(clock.timecode(0, midnight - 1)) == "23:59:59:29"
    assert str(clock.timecode(0, midnight)) == "00:00:00:00"


def test_the_default_rate_follows_the_studio_frame_rate_when_it_is_one_of_the_ten():
    assert rate_for_hz(25.0) is Rate.FPS_25
    assert rate_for_hz(60) is Rate.FPS_60
    assert rate_for_hz(29.97) is Rate.FPS_29_97_NDF
    assert rate_for_hz(23.976) is Rate.FPS_23_976
    assert rate_for_hz(120.0) is Rate.FPS_30
    assert rate_for_hz(29.0) is Rate.FPS_30


@pytest.mark.parametrize("rate", list(Rate), ids=str)
def test_free_run_counts_from_the_start_across_a_minute_and_midnight(rate):
    last_of_minute = Timecode.from_fields(0, 0, 59, rate.nominal - 1, rate)
    clock = StudioClock(TimecodeConfig(rate, FREE_RUN, last_of_minute), origin_ns=5 * SECOND)
    one = rate.frame_start_ns(1)  # the first nanosecond of the second frame (ns from 0)
    assert clock.timecode(5 * SECOND) == last_of_minute
    assert clock.timecode(5 * SECOND + one - 1) == last_of_minute
    separator = ";" if rate.drop_frame else ":"
    assert (
        str(clock.timecode(5 * SECOND + one)) == f"00:01:00{separator}{rate.dropped_per_minute:02d}"
    )
    # An hour of capture time later: exactly an hour's frames at the exact rate.
    hour = clock.timecode(5 * SECOND + 3600 * SECOND)
    assert hour - last_of_minute == int(3600 * rate.fps)
    last_of_day = Timecode(-1, rate)
    assert str(last_of_day).startswith("23:59:59")
    night = StudioClock(TimecodeConfig(rate, FREE_RUN, last_of_day), origin_ns=0)
    assert str(night.timecode(one)) == f"00:00:00{separator}00"
    assert night.timecode(one - 1) == last_of_day


def test_free_run_is_counted_on_the_monotonic_clock_from_the_bridge_start():
    start = Timecode.parse("10:00:00:00", Rate.FPS_25)
    clock = StudioClock(free_run(Rate.FPS_25, "10:00:00:00"), origin_ns=1_000)
    for k in (0, 1, 24, 25, 90_000):
        assert clock.timecode(1_000 + k * 40_000_000) == start + k
        assert clock.timecode(1_000 + k * 40_000_000 - 1) == start + (k - 1)


def speed_max_frames(studio_toml: str, reads: int = 300):
    studio = config.loads(f"[output]\nport = {free_udp_port()}\n" + studio_toml, "studio.toml")
    bridge = Bridge(studio, publish_live=False, status_port=free_udp_port())
    frames = []
    bridge.on_frame.append(frames.append)
    try:
        runner = bridge.runners[0]
        runner.reader.connect()
        for _ in range(reads):
            runner.deliver(runner.reader.read(), arrival_ns=123)
        return frames, runner.reader.motion.rate_hz, bridge
    finally:
        bridge.stop()


SPEED_MAX = '[[device]]\nname = "sim"\nurl = "sim://clap?speed=max&seed=4"\n'


@pytest.mark.parametrize("rate", ["29.97df", "25", "23.976", "59.94ndf"])
def test_a_speed_max_performer_counts_its_own_time_from_the_start(rate):
    start = "00:59:58;00" if rate.endswith("df") and "ndf" not in rate else "00:59:58:00"
    frames, rate_hz, _ = speed_max_frames(
        f'[timecode]\nrate = "{rate}"\nsource = "free-run"\nstart = "{start}"\n' + SPEED_MAX
    )
    first = Timecode.parse(start, rate)
    fps = first.rate.fps
    assert len(frames) == 300
    for k, frame in enumerate(frames):  # performance time k / rate_hz
        assert frame.timecode == first + int(Fraction(k) / Fraction(rate_hz) * fps), k
        assert frame.performer == 0
    assert str(frames[-1].timecode).startswith("01:00:0")  # across the hour


def test_a_speed_max_take_gets_the_same_timecodes_every_time():
    table = '[timecode]\nrate = "30"\nsource = "free-run"\nstart = "23:59:59:00"\n'
    once, _, _ = speed_max_frames(table + SPEED_MAX)
    again, _, _ = speed_max_frames(table + SPEED_MAX)
    assert [f.timecode for f in once] == [f.timecode for f in again]
    assert str(once[-1].timecode).startswith("00:00:0")  # across midnight


def test_a_speed_max_performer_under_time_of_day_counts_from_midnight():
    frames, rate_hz, bridge = speed_max_frames(SPEED_MAX, reads=10)
    assert bridge.studio.timecode.source == TIME_OF_DAY
    assert [str(f.timecode) for f in frames[:3]] == ["00:00:00:00", "00:00:00:00", "00:00:00:01"]
    assert rate_hz == 60  # two samples a frame at the default 30


def test_real_frames_of_an_emulated_fastrak_carry_studio_time_and_timecode(tmp_path, zone):
    zone("LLT-3")
    motion = open_motion("sim://clap?height=1.7&seed=3&speed=max")
    emulator = FastrakEmulator(PtyLink(tmp_path / "fastrak"), motion, [0, 1])
    studio = config.loads(
        f"""
[output]
port = {free_udp_port()}
rate_hz = 60
[[device]]
name = "fastrak"
url = "fastrak://{tmp_path}/fastrak?baud=115200&format=binary&stations=1,2"
points = {{ 1 = "waist", 2 = "neck" }}
""",
        "studio.toml",
    )
    bridge = Bridge(studio, status_port=free_udp_port())
    frames = []
    bridge.on_frame.append(frames.append)
    stop = threading.Event()
    thread = threading.Thread(target=emulator.run, args=(stop,), daemon=True)
    thread.start()
    bridge.start()
    try:
        deadline = time.monotonic() + 5
        while len(frames) < 30 and time.monotonic() < deadline:
            time.sleep(0.05)
        realtime_now = time.time_ns()
        status = bridge.status()
    finally:
        bridge.stop()
        stop.set()
        thread.join(timeout=3)
        emulator.link.close()
    assert len(frames) >= 30
    clock = bridge.studio_clock
    for frame in frames:
        # studio = monotonic + the measured offset (taken again at most once a second).
        drift = frame.studio_time_ns - frame.capture_time_ns - clock.offset.offset_ns
        assert abs(drift) < 1_000_000
        assert frame.studio_time_ns <= realtime_now + 1_000_000
        assert frame.timecode.rate is Rate.FPS_60  # from rate_hz
        local = frame.studio_time_ns + 3 * 3600 * SECOND
        assert frame.timecode == Timecode.from_ns(local % NS_PER_DAY, Rate.FPS_60)
        assert frame.performer == 0
    assert status["timecode"]["rate"] == "60"
    assert status["timecode"]["source"] == "time-of-day"
    assert status["timecode"]["current"] == str(bridge.last_timecode)


def test_free_run_frames_of_a_running_bridge_count_from_its_start():
    studio = config.loads(
        f"""
[output]
port = {free_udp_port()}
[timecode]
rate = "29.97df"
source = "free-run"
start = "09:59:59;00"
[[device]]
name = "sim"
url = "sim://clap?seed=2"
""",
        "studio.toml",
    )
    bridge = Bridge(studio, publish_live=False, status_port=free_udp_port())
    frames = []
    bridge.on_frame.append(frames.append)
    bridge.start()
    try:
        deadline = time.monotonic() + 5
        while len(frames) < 20 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        bridge.stop()
    start = studio.timecode.start
    for frame in frames:
        elapsed = frame.capture_time_ns - bridge.studio_clock.origin_ns
        assert frame.timecode == start + Rate.FPS_29_97_DF.frame_at_ns(elapsed)
    assert str(frames[0].timecode).startswith("09:59:59;")


@pytest.mark.parametrize("rate", list(Rate), ids=str)
@pytest.mark.parametrize("tz", ["UTC0", "CET-1CEST,M3.5.0,M10.5.0/3", "EST5EDT"])
def test_the_grid_receivers_lock_to_labels_every_instant_as_the_clock_does(rate, tz, zone):
    """Time of day: the announced grid's frame of any studio instant is the frame the
    bridge stamps it with, and the frame's start is where the label changes."""
    zone(tz)
    clock = StudioClock(TimecodeConfig(rate))
    now = unix_ns(2026, 12, 23, 14, 30, 15, 500_000_000)
    grid = clock.grid(now)
    for step_ns in (0, 1, 17_000_000, 3_600 * SECOND + 123_456_789, 9 * 3_600 * SECOND):
        instant = now + step_ns
        if local_time_of_day_ns(instant) // NS_PER_DAY != local_time_of_day_ns(now) // NS_PER_DAY:
            # Past local midnight the count restarts (a day is not whole frames at the
            # 1000/1001 rates): the grid announced after midnight is the one that holds.
            grid = clock.grid(instant)
        frame = grid.frame_at(instant)
        assert grid.timecode(frame) == clock.timecode(0, instant)
        start = grid.start_ns(frame)
        assert clock.timecode(0, start) == grid.timecode(frame)
        assert clock.timecode(0, start - 1) == grid.timecode(frame - 1)


@pytest.mark.parametrize("rate", [Rate.FPS_25, Rate.FPS_29_97_DF, Rate.FPS_59_94_NDF], ids=str)
def test_a_free_run_grid_starts_the_start_timecode_where_the_bridge_started(rate):
    start = Timecode.parse("10:00:00:00", rate.spelling) if not rate.drop_frame else None
    start = start or Timecode.parse("10:00:00;00", rate.spelling)
    clock = StudioClock(TimecodeConfig(rate, FREE_RUN, start))
    grid = clock.grid()
    origin_studio = clock.origin_ns + clock.offset.offset_ns
    assert abs(grid.anchor_ns - origin_studio) <= 2 * clock.offset.error_ns + 1000
    assert grid.timecode(grid.anchor_frame) == start
    for frames in (1, 25, 1800, 108_000):
        capture = clock.origin_ns + rate.frame_start_ns(frames)
        assert grid.timecode(grid.frame_at(grid.start_ns(grid.anchor_frame + frames))) == (
            clock.timecode(capture)
        )
    assert clock.grid() == grid  # fixed: re-measuring the offset never moves it
