"""Every command's bad input: exit status 2 and one line on stderr naming the argument,
file or byte and the form expected; never a traceback. Run in-process (fast), plus the
cases that need a real process (a closed pipe, a signal)."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from lucy_live.bridge import cli
from lucy_live.common import take, wire

from ..ports import free_udp_port

REPO = Path(__file__).resolve().parents[2]


def _take(path: Path, count: int = 3, gap_ns: int = 10_000_000) -> Path:
    with take.TakeWriter(path, {"studio": {}}) as writer:
        for i in range(count):
            frame = wire.Frame(sequence=i, capture_time_ns=i * gap_ns)
            frame.status[:] = wire.STATUS_OK
            writer.append_frame(wire.encode(frame))
    return path


def _non_object_header(path: Path) -> Path:
    payload = b"[1, 2, 3]"
    path.write_bytes(
        take.FILE_HEADER.pack(take.FILE_MAGIC, take.FORMAT_VERSION, 0)
        + take.encode_record(take.KIND_HEADER, payload)
    )
    return path


def _studio(path: Path, output: str) -> Path:
    path.write_text(f'[output]\n{output}\n[[device]]\nname = "p"\nurl = "sim://clap"\n')
    return path


def _run(argv, capsys) -> tuple[int, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exit_info:  # argparse
        code = exit_info.code
    return code, capsys.readouterr().err


CASES = {
    "dump a missing file": (
        lambda d: ["dump", str(d / "none.take"), "--json"],
        [r"none\.take: no such take file"],
    ),
    "dump a directory": (lambda d: ["dump", str(d), "--json"], ["is a directory"]),
    "dump a non-object header": (
        lambda d: ["dump", str(_non_object_header(d / "list.take")), "--json"],
        [r"list\.take: header record at byte 12 is a JSON list; expected an object"],
    ),
    "dump a file that is not a take": (
        lambda d: ["dump", str(_studio(d / "s.toml", "")), "--json"],
        [r"s\.toml: bytes 0-7 are .*; expected b'LUCYTAKE'"],
    ),
    "replay to port 70000": (
        lambda d: ["replay", str(_take(d / "t.take")), "--port", "70000"],
        ["argument --port: 70000 is not a UDP port 1..65535"],
    ),
    "replay to a host that does not resolve": (
        lambda d: ["replay", str(_take(d / "t.take")), "--address", "nosuchhost.invalid"],
        ["argument --address: 'nosuchhost.invalid' does not resolve"],
    ),
    "replay at a negative speed": (
        lambda d: ["replay", str(_take(d / "t.take")), "--speed", "-1"],
        ["argument --speed: -1 must be a finite number >= 0"],
    ),
    "monitor on port 70000": (
        lambda d: ["monitor", "--port", "70000"],
        ["argument --port: 70000 is not a UDP port"],
    ),
    "monitor on port 65535 (status on 65536)": (
        lambda d: ["monitor", "--port", "65535"],
        ["argument --port: 65535: the status port is PORT \\+ 1; expected 1..65534"],
    ),
    "monitor on a port that is not a number": (
        lambda d: ["monitor", "--port", "abc"],
        ["argument --port: 'abc' is not a UDP port"],
    ),
    "monitor on a host name": (
        lambda d: ["monitor", "--address", "localhost"],
        ["argument --address: 'localhost' is not an IP address"],
    ),
    "monitor with a zero interval": (
        lambda d: ["monitor", "--interval", "0"],
        ["argument --interval: 0 must be a number > 0"],
    ),
    "config port 65535": (
        lambda d: ["run", "--config", str(_studio(d / "s.toml", "port = 65535"))],
        [r"s\.toml: output\.port: 65535 is out of range \(expected a UDP port 1\.\.65534"],
    ),
    "config that does not exist": (
        lambda d: ["run", "--config", str(d / "none.toml")],
        [r"none\.toml"],
    ),
    "record into a missing folder": (
        lambda d: ["record", "--source", "sim://clap", "--out", str(d / "no" / "t.take")],
        [r"t\.take: the folder .*no does not exist"],
    ),
    "record over an existing take": (
        lambda d: ["record", "--source", "sim://clap", "--out", str(_take(d / "t.take"))],
        [r"t\.take: already exists; a take is never overwritten"],
    ),
    "record for negative seconds": (
        lambda d: ["record", "--source", "sim://clap", "--out", "x", "--seconds", "-1"],
        ["argument --seconds: -1 must be a finite number >= 0"],
    ),
    "record from an unknown scheme": (
        lambda d: ["record", "--source", "nosuch://x", "--out", str(d / "t.take")],
        ["nosuch://x: unknown scheme 'nosuch'"],
    ),
    "record from a serial URL without a path": (
        lambda d: ["record", "--source", "fastrak://", "--out", str(d / "t.take")],
        [r"fastrak://: no device path \(expected fastrak://DEVICE"],
    ),
    "record from a VMC URL with a host name": (
        lambda d: ["record", "--source", "vmc+udp://nosuchhost.invalid:39539", "--out", "t"],
        ["'nosuchhost.invalid' is not an IP address to listen on"],
    ),
    "a timecode rate not on the list": (
        lambda d: ["record", "--source", "sim://clap", "--timecode-rate", "28"],
        [
            r"argument --timecode-rate: '28' is not a timecode rate; expected one of 23\.976, "
            r"24, 25, 29\.97df"
        ],
    ),
    "a timecode start past 23:59:59": (
        lambda d: ["run", "--config", "x.toml", "--timecode-start", "24:00:00:00"],
        [r"argument --timecode-start: '24:00:00:00' is not in a day; expected HH 00\.\.23"],
    ),
    "a timecode start of the wrong form": (
        lambda d: ["record", "--source", "sim://clap", "--timecode-start", "1:00:00"],
        [r"argument --timecode-start: '1:00:00' is not a timecode; expected HH:MM:SS:FF"],
    ),
    "a drop-frame start that does not exist": (
        lambda d: [
            "run",
            "--config",
            str(_studio(d / "s.toml", "")),
            "--timecode-rate",
            "29.97df",
            "--timecode-start",
            "00:01:00;00",
        ],
        [
            r"--timecode-start 00:01:00;00: timecode 00:01:00;00 does not exist at 29\.97df: "
            r"drop-frame skips .* starts at 00:01:00;02"
        ],
    ),
    "a drop-frame start at a non-drop rate": (
        lambda d: [
            "record",
            "--source",
            "sim://clap",
            "--out",
            str(d),
            "--timecode-rate",
            "25",
            "--timecode-start",
            "10:00:00;00",
        ],
        [r"--timecode-start 10:00:00;00: .*has ';' \(drop-frame\) but 25 is non-drop"],
    ),
    "a rate the config's free-run start does not exist at": (
        lambda d: [
            "run",
            "--config",
            str(
                _studio(
                    d / "s.toml",
                    '[timecode]\nrate = "29.97df"\nsource = "free-run"\nstart = "01:00:00;00"',
                )
            ),
            "--timecode-rate",
            "25",
        ],
        [r"--timecode-rate 25 \(the config's free-run start 01:00:00;00\): .*25 is non-drop"],
    ),
    "a slate that is not a file name": (
        lambda d: ["record", "--source", "sim://clap", "--slate", "../x"],
        [r"argument --slate: slate '\.\./x' is not a take name: expected letters, digits"],
    ),
    "emulate onto an existing file": (
        lambda d: [
            "emulate",
            "adc",
            "--link",
            str(_studio(d / "keep.toml", "")),
            "--motion",
            "sim://clap",
        ],
        [r"keep\.toml already exists and this emulator did not make it"],
    ),
    "an unknown command": (lambda d: ["explode"], ["argument COMMAND: invalid choice"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_exits_2_with_one_line(case, tmp_path, capsys):
    make_argv, patterns = CASES[case]
    code, err = _run(make_argv(tmp_path), capsys)
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for pattern in patterns:
        assert re.search(pattern, lines[0]), (pattern, lines[0])


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_dump_of_an_unreadable_take(tmp_path, capsys):
    path = _take(tmp_path / "t.take")
    path.chmod(0)
    code, err = _run(["dump", str(path), "--json"], capsys)
    assert code == 2 and "permission denied" in err and len(err.strip().splitlines()) == 1


def _bridge(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *args],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def test_dump_into_a_closed_pipe_ends_quietly(tmp_path):
    path = _take(tmp_path / "long.take", count=3000)
    process = _bridge("dump", str(path), "--json", stdout=subprocess.PIPE)
    assert process.stdout.readline().startswith('{"header"')
    process.stdout.close()  # `| head -1`
    err = process.stderr.read()
    assert process.wait(timeout=30) == 0
    assert err == ""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_replay_ends_at_a_signal_while_it_waits_out_a_gap(tmp_path, signum):
    path = _take(tmp_path / "gap.take", count=2, gap_ns=600 * 10**9)  # ten minutes apart
    port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", port))
        receiver.settimeout(30)
        process = _bridge("replay", str(path), "--port", str(port))
        wire.decode(receiver.recv(2048))  # the first frame: now it waits
        process.send_signal(signum)
        assert process.wait(timeout=30) == 0
    assert "1 frames sent" in process.stderr.read()
