"""``emulate``, ``profile``, ``dump`` and ``run --config`` on bad input: exit status 2 and
one line on stderr naming the argument, file or value and the form expected; never a
traceback, never a flood, never a read without end (see ``test_cli_sweep.py`` for the
other commands). The cases that could hang or eat memory on a broken build run in a
child process with a time and memory limit."""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lucy_live.bridge import cli
from lucy_live.common import take

REPO = Path(__file__).resolve().parents[2]


def _run(argv, capsys) -> tuple[int, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exit_info:  # argparse
        code = exit_info.code
    return code, capsys.readouterr().err


def _take_with_header(path: Path, payload: bytes, kind: int = take.KIND_HEADER) -> Path:
    path.write_bytes(
        take.FILE_HEADER.pack(take.FILE_MAGIC, take.FORMAT_VERSION, 0)
        + take.encode_record(kind, payload)
    )
    return path


def _nested(depth: int) -> bytes:
    return b'{"format": "lucy-live.take", "deep": ' + b"[" * depth + b"]" * depth + b"}"


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _emulate(device: str, *extra: str, seconds: str = "0.2") -> list[str]:
    motion = [] if "--motion" in extra else ["--motion", "sim://clap"]
    return ["emulate", device, *extra, *motion, "--seconds", seconds]


CASES = {
    "profile into a folder that cannot be made": (
        lambda d: ["profile", "sim://clap", "--out", "/proc/p.json"],
        [r"--out /proc/p\.json: cannot write the profile: .*; expected a \.json file"],
    ),
    "profile onto a folder": (
        lambda d: ["profile", "sim://clap", "--out", str(d)],
        [r"--out .*: is a folder; expected a \.json file"],
    ),
    "emulate to port 99999": (
        lambda d: _emulate("vmc", "--to", "localhost:99999", "--motion", "sim://clap"),
        [r"localhost:99999: port 99999 is out of range 1\.\.65535"],
    ),
    "emulate to a host that does not resolve": (
        lambda d: _emulate("vmc", "--to", "nosuchhost.invalid:4000", "--motion", "sim://clap"),
        [r"--to nosuchhost\.invalid:4000: 'nosuchhost\.invalid' does not resolve; expected"],
    ),
    "emulate onto a link in /proc": (
        lambda d: _emulate("fastrak", "--link", "/proc/x/y", "--motion", "sim://clap"),
        [r"/proc/x/y: cannot make the link"],
    ),
    "emulate vmc driven by the camera": (
        lambda d: _emulate("vmc", "--to", "127.0.0.1:9", "--motion", "sim://camera"),
        [r"--motion sim://camera: vmc carries a performer's sensors; expected a performer"],
    ),
    "emulate fastrak driven by the camera": (
        lambda d: _emulate("fastrak", "--link", str(d / "f"), "--motion", "sim://camera"),
        [r"--motion sim://camera: fastrak carries a performer's sensors; expected a performer"],
    ),
    "emulate freed driven by a performer": (
        lambda d: _emulate("freed", "--to", "127.0.0.1:9", "--motion", "sim://clap"),
        [r"--motion sim://clap: freed is a camera head; expected sim://camera"],
    ),
    "emulate at a negative rate": (
        lambda d: _emulate("freed", "--to", "127.0.0.1:9", "--motion", "sim://camera", "--rate=-5"),
        [r"argument --rate: '-5': expected records per second, a finite number > 0"],
    ),
    "emulate at rate nan": (
        lambda d: _emulate(
            "freed", "--to", "127.0.0.1:9", "--motion", "sim://camera", "--rate=nan"
        ),
        [r"argument --rate: 'nan': expected records per second"],
    ),
    "emulate at rate 0": (
        lambda d: _emulate("adc", "--link", str(d / "a"), "--motion", "sim://clap", "--rate", "0"),
        [r"argument --rate: '0': expected records per second"],
    ),
    "emulate for nan seconds": (
        lambda d: _emulate("adc", "--link", str(d / "a"), seconds="nan"),
        [r"argument --seconds: nan must be a finite number"],
    ),
    "emulate vanishing after nan seconds": (
        lambda d: _emulate("adc", "--link", str(d / "a"), "--vanish=1", "--vanish-at=nan"),
        [r"argument --vanish-at: nan must be a finite number >= 0"],
    ),
    "dump a header nested 100k deep": (
        lambda d: ["dump", str(_take_with_header(d / "deep.take", _nested(100_000)))],
        [r"deep\.take: header record at byte 12 is nested too deep .*; expected a JSON object"],
    ),
    "dump a header copy nested 100k deep": (
        lambda d: [
            "dump",
            str(_take_with_header(d / "c.take", _nested(100_000), take.KIND_HEADER_COPY)),
            "--json",
        ],
        [r"c\.take: header record at byte 12 is nested too deep"],
    ),
    "dump a FIFO": (
        lambda d: ["dump", str(_fifo(d / "pipe"))],
        [r"pipe: is a FIFO, not a take file; expected a regular file"],
    ),
    "dump a character device": (
        lambda d: ["dump", "/dev/zero", "--json"],
        [r"/dev/zero: is a character device, not a take file; expected a regular file"],
    ),
    "run an emulated device at rate 0": (
        lambda d: ["run", "--emulate", "--seconds", "0.2", "--config", str(_adc_at_rate(d, 0))],
        [r"strain: emulate\.rate = 0: expected records per second, a finite number > 0"],
    ),
    "run an emulated tracker driven by the camera": (
        lambda d: ["run", "--emulate", "--seconds", "0.2", "--config", str(_tracker_by_camera(d))],
        [r"t: emulate\.motion sim://camera: fastrak carries a performer's sensors"],
    ),
    "run a config that is a FIFO": (
        lambda d: ["run", "--config", str(_fifo(d / "studio.toml"))],
        [r"studio\.toml: is a FIFO, not a TOML studio config; expected a regular file"],
    ),
    "run a config that never ends": (
        lambda d: ["run", "--config", "/dev/zero"],
        [r"/dev/zero: is a character device, not a TOML studio config"],
    ),
    "run a config that is not UTF-8": (
        lambda d: ["run", "--config", str(_bytes(d / "s.toml", b'[output]\nport = "\xff"\n'))],
        [r"s\.toml: byte 17 \(0xff\) is not UTF-8; expected a UTF-8 TOML studio config"],
    ),
}


def _adc_at_rate(folder: Path, rate: float) -> Path:
    return _bytes(
        folder / "adc.toml",
        f'[[device]]\nname = "strain"\nurl = "adc://{folder}/adc?channels=9"\n'
        f'[device.emulate]\nmotion = "sim://clap"\nrate = {rate}\n'.encode(),
    )


def _tracker_by_camera(folder: Path) -> Path:
    return _bytes(
        folder / "fastrak.toml",
        f'[[device]]\nname = "t"\nurl = "fastrak://{folder}/f?stations=1"\n'
        'points = { 1 = "waist" }\n[device.emulate]\nmotion = "sim://camera"\n'.encode(),
    )


def _bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_exits_2_with_one_line(case, tmp_path):
    """In a child process: a case that blocks or reads without end on a broken build is
    killed (time, 2 GiB of address space), not the test run."""
    argv = CASES[case][0](tmp_path)
    started = time.monotonic()
    try:
        done = subprocess.run(
            [sys.executable, "-m", "lucy_live.bridge", *argv],
            cwd=REPO,
            env=dict(os.environ, PYTHONPATH=str(REPO)),
            capture_output=True,
            text=True,
            timeout=30,
            preexec_fn=_limit_memory,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{argv} did not end in 30 s")
    err = done.stderr
    assert done.returncode == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for pattern in CASES[case][1]:
        assert re.search(pattern, lines[0]), (pattern, lines[0])
    assert time.monotonic() - started < 30


def test_emulate_for_seconds_ends_without_a_host(tmp_path):
    """No host ever opens the link or starts the stream: the device's time runs from
    power-on, and the run ends on time (exit 0)."""
    started = time.monotonic()
    argv = _emulate("fastrak", "--link", str(tmp_path / "fastrak"), seconds="1")
    done = subprocess.run(
        [sys.executable, "-m", "lucy_live.bridge", *argv],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert time.monotonic() - started < 20
    assert not (tmp_path / "fastrak").exists()


def test_a_deep_header_within_the_limit_still_dumps(tmp_path, capsys):
    """Nesting is refused only where the JSON reader cannot follow it; a header nested a
    few hundred deep (odd, not absurd) dumps as before."""
    path = _take_with_header(tmp_path / "d.take", _nested(200))
    code, err = _run(["dump", str(path), "--json"], capsys)
    assert code == 0, err
