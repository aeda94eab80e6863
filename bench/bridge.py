"""Bridge benchmarks: parser throughput, CPU share of a live studio, record-to-datagram
latency. Writes ``docs/bench-bridge.md`` (run ``python bench/bridge.py``; ``make bench``).

Every figure is a median over repeated runs in this one invocation, with the machine and
Python named in the report, so ratios between lines are meaningful; absolute numbers
depend on the machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import os
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lucy_live.bridge.devices import adc, fastrak, flock, freed, glove5dt, liberty
from lucy_live.bridge.emulators.pty_link import PtyLink
from lucy_live.bridge.samples import CameraRecord
from lucy_live.common import wire
from lucy_live.common.body import BODY_POINTS
from lucy_live.common.rotation_floats import quat_from_euler_deg

REPO = Path(__file__).resolve().parents[1]

CHUNK = 4096  # bytes per feed: about what one read of a busy serial port returns


def _poses(count: int):
    for i in range(count):
        angle = (i % 360) - 180.0
        yield (
            (10.0 + i % 7, -5.0 + i % 11, 20.0 - i % 13),
            (angle, (i % 170) - 85.0, -angle / 2),
        )


def parse_rate(name: str, stream: bytes, records: int, make_parser, repeats: int) -> dict:
    rates = []
    for _ in range(repeats):
        parser = make_parser()
        feed = parser.feed
        start = time.perf_counter()
        got = 0
        for offset in range(0, len(stream), CHUNK):
            got += len(feed(stream[offset : offset + CHUNK]))
        elapsed = time.perf_counter() - start
        if got != records:
            raise SystemExit(f"{name}: parsed {got} of {records} records")
        rates.append(records / elapsed)
    return {"name": name, "median": statistics.median(rates), "runs": rates}


def bench_parsers(records: int, repeats: int) -> list[dict]:
    results = []
    output_list = fastrak.OutputList((2, 11, 1))
    lists = {s: output_list for s in (1, 2, 3, 4)}
    for binary in (True, False):
        stream = b"".join(
            fastrak.encode_record(
                1 + i % 4,
                output_list,
                binary=binary,
                position=p,
                quaternion=quat_from_euler_deg(*e),
            )
            for i, (p, e) in enumerate(_poses(records))
        )
        results.append(
            parse_rate(
                f"FASTRAK {'binary' if binary else 'ASCII'} 2,11,1 (4 stations)",
                stream,
                records,
                lambda b=binary: fastrak.FastrakParser(lists, binary=b),
                repeats,
            )
        )
    for mode_name in ("position_quaternion", "position_angles"):
        mode = flock.DATA_MODES[mode_name]
        stream = b"".join(
            flock.encode_record(
                mode,
                position_in=p,
                euler_deg=e,
                quaternion=quat_from_euler_deg(*e),
                scale_in=72,
                address=1 + i % 7,
            )
            for i, (p, e) in enumerate(_poses(records))
        )
        results.append(
            parse_rate(
                f"Flock group mode {mode_name} (7 birds, 72 in)",
                stream,
                records,
                lambda m=mode: flock.FlockParser({a: m for a in range(1, 8)}, scale_in=72),
                repeats,
            )
        )
    stream = b"".join(
        liberty.encode_record(1 + i % 8, position_in=p) for i, (p, _) in enumerate(_poses(records))
    )
    results.append(
        parse_rate(
            "Liberty binary 2,7 (8 sensors)", stream, records, liberty.LibertyParser, repeats
        )
    )
    stream = b"".join(
        freed.encode_d1(CameraRecord(1, e[0], e[1] / 2, 0.0, (1.0, 2.0, 1.5), i % 4096, 99, 0))
        for i, (_, e) in enumerate(_poses(records // 4))
    )
    results.append(parse_rate("FreeD D1 stream", stream, records // 4, freed.FreedParser, repeats))
    stream = b"".join(glove5dt.encode_frame(((i % 255) / 255,) * 5) for i in range(records // 4))
    results.append(
        parse_rate("5DT Glove 5 frames", stream, records // 4, glove5dt.Glove5dtParser, repeats)
    )
    stream = b"".join(
        adc.encode_line(tuple(((i + c) % 100) / 100 for c in range(9))) for i in range(records // 4)
    )
    results.append(
        parse_rate("ADC lines, 9 channels", stream, records // 4, adc.AdcParser, repeats)
    )
    frame = wire.Frame(sequence=1)
    frame.status[:] = wire.STATUS_OK
    frame.strain_status = wire.STATUS_OK
    frame.strain = wire.np.zeros(9, dtype=wire.np.float32)
    frame.camera = wire.CameraState()
    datagram = wire.encode(frame)
    for label, function, argument in (
        (f"wire v{wire.VERSION} encode", wire.encode, frame),
        (f"wire v{wire.VERSION} decode", wire.decode, datagram),
    ):
        rates = []
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(20000):
                function(argument)
            rates.append(20000 / (time.perf_counter() - start))
        results.append({"name": label, "median": statistics.median(rates), "runs": rates})
    return results


def _cpu_ticks(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime (this process, all threads)


def _bridge_process(config_path: Path, seconds: float) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "run",
            "--config",
            str(config_path),
            "--seconds",
            str(seconds),
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )


def bench_cpu_share(window_s: float, repeats: int) -> dict:
    """Seven birds at 120 Hz from an emulator process; the bridge in another process
    reading them, assembling and publishing 120 frames/s; its CPU over a steady window."""
    shares = []
    frames_per_s = []
    ticks_per_s = os.sysconf("SC_CLK_TCK")
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="lucy-bench-") as tmp:
            link = Path(tmp) / "flock"
            receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            receiver.bind(("127.0.0.1", 0))
            receiver.settimeout(0.2)
            port = receiver.getsockname()[1]
            env = dict(os.environ, PYTHONPATH=str(REPO))
            emulator = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "lucy_live.bridge",
                    "emulate",
                    "flock",
                    "--link",
                    str(link),
                    "--rate",
                    "120",
                    "--motion",
                    "sim://calisthenics?seed=1&speed=1",
                ],
                cwd=REPO,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            while not link.exists():
                time.sleep(0.02)
            config_path = Path(tmp) / "studio.toml"
            points = "\n".join(f'{i + 1} = "{n}"' for i, n in enumerate(BODY_POINTS))
            config_path.write_text(
                f"[output]\nport = {port}\n[[device]]\n"
                f'url = "flock://{link}?birds=7&scale=72&mode=position_quaternion&reset=0"\n'
                f"[device.points]\n{points}\n"
            )
            bridge = _bridge_process(config_path, window_s + 6.0)
            # Steady state: skip start-up (imports, set-up), then measure a window.
            time.sleep(3.0)
            ticks_start, wall_start = _cpu_ticks(bridge.pid), time.monotonic()
            received = 0
            while time.monotonic() - wall_start < window_s:
                try:
                    frame = wire.decode(receiver.recvfrom(2048)[0])
                except TimeoutError:
                    continue
                if frame.sent_time_ns >= wall_start * 1e9:  # not the start-up backlog
                    received += 1
            ticks_end, wall_end = _cpu_ticks(bridge.pid), time.monotonic()
            bridge.wait(30)
            emulator.terminate()
            emulator.wait(10)
            receiver.close()
            shares.append((ticks_end - ticks_start) / ticks_per_s / (wall_end - wall_start))
            frames_per_s.append(received / (wall_end - wall_start))
    return {
        "median_share": statistics.median(shares),
        "runs": shares,
        "frames_per_s": statistics.median(frames_per_s),
    }


def bench_latency(records: int) -> dict:
    """Last byte of a FASTRAK record written to the pty -> datagram sent by the bridge
    (both CLOCK_MONOTONIC on this machine). The bench plays the unit: 4 stations, binary
    2,11,1, one cycle per write at 120 Hz (30 cycles/s), in real time."""
    output_list = fastrak.OutputList((2, 11, 1))
    with tempfile.TemporaryDirectory(prefix="lucy-bench-") as tmp:
        link_path = Path(tmp) / "fastrak"
        link = PtyLink(link_path)
        receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        receiver.bind(("127.0.0.1", 0))
        receiver.setblocking(False)
        port = receiver.getsockname()[1]
        config_path = Path(tmp) / "studio.toml"
        config_path.write_text(
            f"[output]\nport = {port}\n[[device]]\n"
            f'url = "fastrak://{link_path}?format=binary&stations=1,2,3,4&list=2,11,1"\n'
            'points = { 1 = "waist", 2 = "neck", 3 = "head", 4 = "hand.L" }\n'
        )
        bridge = _bridge_process(config_path, records / 30 + 10)
        # Wait for the reader's set-up (it ends with 'C': continuous on).
        commands = b""
        deadline = time.monotonic() + 20
        while not commands.endswith(b"C") and time.monotonic() < deadline:
            commands += link.read()
            time.sleep(0.01)
        time.sleep(0.3)
        written: list[int] = []
        latencies: list[float] = []
        cycle = b"".join(
            fastrak.encode_record(s, output_list, binary=True, position=(s, 2.0, 3.0))
            for s in (1, 2, 3, 4)
        )
        start = time.monotonic()
        for k in range(records):
            due = start + k / 30.0
            while (now := time.monotonic()) < due:
                time.sleep(min(due - now, 0.002))
            os.write(link.master, cycle)
            written.append(time.monotonic_ns())
            time.sleep(0.001)
            while True:
                try:
                    data, _ = receiver.recvfrom(2048)
                except BlockingIOError:
                    break
                frame = wire.decode(data)
                if frame.status[0] == wire.STATUS_OK:
                    latencies.append((frame.sent_time_ns - written[-1]) / 1000.0)
        bridge.terminate()
        bridge.wait(10)
        link.close()
        receiver.close()
    latencies = [v for v in latencies if v >= 0]
    latencies.sort()
    return {
        "median_us": statistics.median(latencies),
        "p90_us": latencies[int(0.9 * len(latencies))],
        "p99_us": latencies[int(0.99 * len(latencies))],
        "count": len(latencies),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--cpu-window", type=float, default=8.0)
    parser.add_argument("--latency-records", type=int, default=300)
    parser.add_argument("--out", default=str(REPO / "docs" / "bench-bridge.md"))
    args = parser.parse_args(argv)

    parsers = bench_parsers(args.records, args.repeats)
    for r in parsers:
        print(f"{r['name']:50s} {r['median']:12,.0f} /s", flush=True)
    cpu = bench_cpu_share(args.cpu_window, 3)
    print(
        f"CPU share, 7 sensors at 120 Hz: {cpu['median_share'] * 100:.2f}% "
        f"({cpu['frames_per_s']:.1f} frames/s)",
        flush=True,
    )
    latency = bench_latency(args.latency_records)
    print(f"last byte -> datagram: median {latency['median_us']:.0f} us", flush=True)

    cpu_model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu_model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    fastrak_binary = parsers[0]["median"]
    lines = [
        "# Bridge benchmarks",
        "",
        "Made by `python bench/bridge.py` (part of `make bench`); every number below comes "
        "from one run of it, so ratios between lines hold. Medians over repeated runs.",
        "",
        f"- Machine: {cpu_model}, {os.cpu_count()} logical CPUs, shared with other work while "
        "measured (absolute figures vary with load).",
        f"- Python {platform.python_version()} on {platform.system()} {platform.release()}; "
        f"{args.records:,} records per parser run, fed in {CHUNK}-byte chunks, "
        f"{args.repeats} runs.",
        f"- Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        "## Parsing, one core (pure Python)",
        "",
        "| parser | records/s (median) | relative to FASTRAK binary |",
        "|---|---:|---:|",
    ]
    for r in parsers:
        lines.append(f"| {r['name']} | {r['median']:,.0f} | {r['median'] / fastrak_binary:.2f} |")
    target = 100_000
    flock_rate = parsers[2]["median"]
    lines += [
        "",
        f"Target: FASTRAK binary and Flock at {target:,} records/s or more. FASTRAK binary: "
        f"{fastrak_binary:,.0f} ({'met' if fastrak_binary >= target else 'NOT met'}); "
        f"Flock position/quaternion: {flock_rate:,.0f} "
        f"({'met' if flock_rate >= target else 'NOT met'}).",
        "",
        "## A live studio: seven sensors at 120 Hz",
        "",
        "An emulator process streams a Flock of seven birds in group mode at 120 cycles/s "
        "(position/quaternion, 72 in) on a pty; the bridge (`lucy-bridge run`, a separate "
        "process) reads it with pyserial, assembles a frame per cycle and sends it over UDP. "
        f"CPU time of the bridge process over a {args.cpu_window:.0f} s steady window "
        "(after 3 s of start-up), from /proc, divided by wall time:",
        "",
        f"- CPU share: **{cpu['median_share'] * 100:.2f}% of one core** (median of 3 runs: "
        + ", ".join(f"{s * 100:.2f}%" for s in cpu["runs"])
        + f"); target under 5%: {'met' if cpu['median_share'] < 0.05 else 'NOT met'}.",
        f"- Frames received: {cpu['frames_per_s']:.1f} per second.",
        "",
        "## Latency: last byte of a record to datagram sent",
        "",
        "The benchmark plays a FASTRAK unit on a pty (4 stations, binary 2,11,1, one cycle "
        "per write at 30 cycles/s) and timestamps each write; the bridge process stamps each "
        "datagram's `sent_time_ns` just before `sendto`. Both are CLOCK_MONOTONIC on this "
        "machine, so the difference is the whole path: pty, pyserial read, parse, "
        "placement, assembly, encoding.",
        "",
        f"- Median **{latency['median_us']:.0f} us**, 90th percentile "
        f"{latency['p90_us']:.0f} us, 99th {latency['p99_us']:.0f} us, over "
        f"{latency['count']} frames; target median under 1 ms: "
        f"{'met' if latency['median_us'] < 1000 else 'NOT met'}.",
        "",
    ]
    Path(args.out).write_text("\n".join(lines))
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
