"""A device driven far faster than it is set up for (issue 21): a Flock at 1000 Hz where
it measures at about 100 Hz saturated a core with no warning. The bridge says so at once,
once, and counts the cycles beyond the rate (the device's ``over_rate`` in the status)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lucy_live.bridge import cli, runtime
from lucy_live.common import take

from ..ports import free_udp_port, listening_monitor


def _studio(tmp_path: Path, rate_hz: float) -> Path:
    # One bird: its emulator keeps up with 1000 cycles a second on a busy machine (seven
    # birds' records cost it more than a millisecond a cycle).
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f'[output]\nport = {free_udp_port()}\nrate_hz = 100\n[[device]]\nname = "flock"\n'
        f'url = "flock://{tmp_path}/flock?birds=1&scale=72&reset=0"\n'
        f'emulate = {{ motion = "sim://clap?seed=2", rate = {rate_hz} }}\n'
        '[device.points]\n1 = "waist"\n'
    )
    return studio


def _record(tmp_path: Path, rate_hz: float, capsys) -> tuple[int, list[str], take.Take]:
    out = tmp_path / "t.take"
    argv = ["record", "--config", str(_studio(tmp_path, rate_hz)), "--emulate"]
    code = cli.main([*argv, "--out", str(out), "--seconds", "3", "--quiet-network"])
    return code, capsys.readouterr().err.splitlines(), take.load(out)


def test_a_flock_driven_at_ten_times_its_rate_is_warned_of_once_and_counted(tmp_path, capsys):
    code, lines, loaded = _record(tmp_path, 1000.0, capsys)
    assert code == 0, lines
    warnings = [line for line in lines if "over_rate" in line and "cycles a second" in line]
    assert len(warnings) == 1, lines  # once, not once a second
    assert warnings[0].startswith("lucy-bridge: flock: ")
    assert "103.3" in warnings[0]
    summary = next(line for line in lines if line.startswith("  flock:"))
    over = int(summary.split(" cycles over the rate")[0].rsplit(" ", 1)[1])
    assert over > 300, summary  # beyond 1.5 x 103.3 a second, for 3 s
    # The warning is in the take too, for whoever reads it later.
    events = [e for e in loaded.events if e.get("event") == "warning"]
    assert any("over_rate" in e["error"] for e in events)


def test_a_flock_at_its_own_rate_is_not_warned_of(tmp_path, capsys):
    code, lines, _ = _record(tmp_path, 100.0, capsys)
    assert code == 0, lines
    assert not any("over_rate" in line for line in lines), lines
    summary = next(line for line in lines if line.startswith("  flock:"))
    assert "over the rate" not in summary


@pytest.mark.parametrize(
    ("url", "hz"),
    [
        ("flock:///dev/ttyS0?birds=3", 103.3),
        ("fastrak:///dev/ttyS0?stations=1,2", 60.0),
        ("fastrak:///dev/ttyS0?stations=1", 120.0),
        ("liberty:///dev/ttyS0", 240.0),
        ("liberty:///dev/ttyS0?model=patriot", 60.0),
        ("adc:///dev/ttyS0", None),
    ],
)
def test_each_serial_device_knows_the_rate_it_sends_at(url, hz):
    from lucy_live.bridge import registry

    assert registry.make_reader(url).nominal_cycle_hz == (pytest.approx(hz) if hz else None)
    assert runtime.OVER_RATE_FACTOR == 1.5


def test_cycles_over_the_rate_are_counted_from_their_arrival_times_and_shown_by_monitor():
    # The runner's own path, deliver(), at arrival times 1 ms apart: a FASTRAK of one
    # station (120 cycles a second) at 1000.
    import time

    from lucy_live.bridge import config
    from lucy_live.bridge.runtime import Bridge
    from lucy_live.bridge.samples import TrackerRecord

    monitor, port = listening_monitor()  # port and port + 1
    studio = config.loads(
        f'[output]\nport = {port}\n[[device]]\nname = "fastrak"\n'
        'url = "fastrak:///dev/null?stations=1"\npoints = { 1 = "waist" }\n'
    )
    bridge = Bridge(studio, publish_live=False)
    runner = bridge.runners[0]
    record = TrackerRecord(1, (0.1, 0.0, 0.2), (1.0, 0.0, 0.0, 0.0))
    start = time.monotonic_ns()
    try:
        for k in range(2002):  # two windows of a second, 1001 cycles each
            runner.deliver([record], start + k * 1_000_000)
        bridge.send_status()
        deadline = time.monotonic() + 20
        while monitor.status is None:
            assert time.monotonic() < deadline
            monitor.poll(0.05)
        line = monitor.report_line()
    finally:
        bridge.stop()
        monitor.close()
    allowed = 120 * runtime.OVER_RATE_FACTOR  # a second
    assert runner.state.over_rate == 2 * (1001 - allowed)
    warnings = [e for e in bridge.events if e.get("event") == "warning"]
    assert len(warnings) == 1 and "1001 cycles a second" in warnings[0]["error"]
    # (no parser read them: the device's own record count is 0)
    assert f"fastrak: DOWN 0 rec 0 err {runner.state.over_rate} over rate" in line
