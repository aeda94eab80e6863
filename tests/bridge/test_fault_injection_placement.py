"""A studio config's transmitter placement is checked (issue 21): ``[1e6, 0, 0]`` put
every frame 1e6 m away, and ``[1e39, 0, 0]`` killed the bridge's threads with
OverflowError (float32 on the wire) and hung ``--seconds``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lucy_live.bridge import config
from lucy_live.bridge.assemble import STUDIO_RANGE_M, Assembler
from lucy_live.bridge.placement import MAX_TRANSMITTER_DISTANCE_M, Placement
from lucy_live.common import wire
from lucy_live.common.body import BODY_POINTS, POINT_COUNT

from ..ports import free_udp_port

REPO = Path(__file__).resolve().parents[2]


def _studio(tmp_path: Path, position: str, units: str = "m") -> Path:
    points = "\n".join(f'{i + 1} = "{name}"' for i, name in enumerate(BODY_POINTS))
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f'[output]\nport = {free_udp_port()}\n[[device]]\nname = "flock"\n'
        f'url = "flock://{tmp_path}/flock?birds=7&scale=72&reset=0"\n'
        f"transmitter = {{ position = {position}, orientation = [0, 1, 0, 0], "
        f'units = "{units}" }}\n'
        'emulate = { motion = "sim://clap?seed=2" }\n'
        f"[device.points]\n{points}\n"
    )
    return studio


@pytest.mark.parametrize(
    ("position", "units"),
    [("[1e6, 0, 0]", "m"), ("[1e39, 0, 0]", "m"), ("[0, 0, 1e4]", "in"), ("[1e300, 0, 0]", "mm")],
)
def test_a_transmitter_beyond_the_studio_is_refused_naming_the_field(tmp_path, position, units):
    with pytest.raises(config.ConfigError) as error:
        config.load(_studio(tmp_path, position, units))
    message = str(error.value)
    assert "studio.toml: device[0].transmitter.position:" in message
    assert f"within {MAX_TRANSMITTER_DISTANCE_M:g} m of the studio origin" in message


def test_a_transmitter_across_a_large_hall_is_accepted(tmp_path):
    studio = config.load(_studio(tmp_path, "[2500, -1200, 90]", "cm"))
    assert studio.devices[0].placement.position == pytest.approx((25.0, -12.0, 0.9))


def test_a_placement_made_in_code_is_checked_as_well():
    with pytest.raises(ValueError, match=r"transmitter position \(1e\+39, 0.0, 0.0\)"):
        Placement((1e39, 0.0, 0.0))
    with pytest.raises(ValueError, match="transmitter position"):
        Placement((float("nan"), 0.0, 0.0))


def test_run_with_a_transmitter_at_1e39_m_ends_at_once_with_one_line(tmp_path):
    # Before: the device and clock threads died with OverflowError and --seconds 2 never
    # ended. A separate process, so that a hang fails the test instead of hanging it.
    studio = _studio(tmp_path, "[1e39, 0, 0]")
    command = ["run", "--config", str(studio), "--emulate", "--seconds", "2"]
    process = subprocess.run(
        [sys.executable, "-m", "lucy_live.bridge", *command],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert process.returncode == 2, process.stderr
    lines = process.stderr.strip().splitlines()
    assert len(lines) == 1, process.stderr
    assert "device[0].transmitter.position" in lines[0]
    assert "Traceback" not in process.stderr


def test_the_assembler_refuses_points_beyond_the_studio_and_counts_them():
    # The last line before the wire: whatever a placement or a reader did, a point beyond
    # STUDIO_RANGE_M (float32 holds up to 3.4e38 m) never reaches a frame.
    assembler = Assembler()
    assembler.expect_points(range(POINT_COUNT))
    assembler.update_point(0, (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0), wire.STATUS_OK, 1)
    assembler.update_point(0, (1e6, 0.0, 0.0), None, wire.STATUS_OK, 2)
    assembler.update_point(1, (1e39, 0.0, 0.0), None, wire.STATUS_OK, 2)
    positions = np.zeros((POINT_COUNT, 3))
    positions[2] = (0.0, STUDIO_RANGE_M * 2, 0.0)
    assembler.update_points(
        positions, np.tile([1.0, 0.0, 0.0, 0.0], (POINT_COUNT, 1)), np.ones(POINT_COUNT, bool), 3
    )
    assert assembler.refused == {"position outside the studio": 2, "point outside the studio": 1}
    frame = assembler.frame(4)
    assert (np.linalg.norm(frame.positions, axis=1) <= STUDIO_RANGE_M).all()
    assert frame.status[2] == wire.STATUS_LOST
    wire.decode(wire.encode(frame))


def test_a_failing_frame_never_ends_the_fallback_clock_nor_hangs_seconds(tmp_path):
    # Whatever raises while a frame is made (here a frame callback, for its first ten
    # frames), the fallback clock goes on, says so once, and --seconds still ends.
    import time

    from lucy_live.bridge.runtime import Bridge

    studio = config.loads(
        f'[output]\nport = {free_udp_port()}\nrate_hz = 50\nclock = "strain"\n'
        f'[[device]]\nname = "strain"\nurl = "adc://{tmp_path}/missing?channels=9"\n'
    )
    bridge = Bridge(studio, status_port=0, publish_live=False, seconds=1.0)
    failures = []

    def fail_at_first(frame) -> None:
        if len(failures) < 10:
            failures.append(frame.sequence)
            raise RuntimeError("a callback's bug")

    bridge.on_frame.append(fail_at_first)
    started = time.monotonic()
    bridge.start()
    try:
        assert bridge.wait(15), "--seconds never ended"
    finally:
        bridge.stop()
    assert time.monotonic() - started < 10
    assert len(failures) == 10 and bridge.frames > 40
    errors = [e for e in bridge.events if e.get("device") == "fallback clock"]
    assert len(errors) == 1 and "RuntimeError: a callback's bug" in errors[0]["error"]
