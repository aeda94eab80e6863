"""A real NDI sender (``NdiSender``) and a real NDI receiver of the same library on
loopback, in a process of their own: ``python -m tests.addon.program.ndi_loopback OUT``.

Run by ``test_ndi.py`` with ``NDI_CONFIG_DIR`` naming a folder whose
``ndi-config.v1.json`` lists 127.0.0.1 (this machine runs no mDNS daemon, so NDI's
discovery finds nothing without it); a process of its own so that the config is in the
environment before the NDI runtime loads, and so that NDI's threads never live in the test
process. It sends :data:`FRAMES` known 320x180 RGBA frames with alpha, receives them as
RGBA, and writes what was sent and what came back to ``OUT/loopback.npz`` and
``OUT/loopback.json`` for the test to judge. Every wait has a deadline: it exits 1 with the
reason when discovery, the connection or a frame does not come (exit 77 when the NDI
library itself is missing, with :class:`NdiUnavailable`'s line).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from lucy_live.addon.program.ndi import NdiError, NdiSender, NdiUnavailable
from lucy_live.common.timecode import Rate, Timecode

WIDTH, HEIGHT = 320, 180
RATE = Rate.FPS_29_97_DF
FIRST = Timecode.parse("01:00:00;00", RATE)
FRAMES = 5
DISCOVERY_S = 10.0
CONNECT_S = 10.0
RECEIVE_S = 10.0
EXIT_NO_LIBRARY = 77


def pattern(k: int) -> np.ndarray:
    """Frame ``k``'s known picture: red a horizontal ramp, green a vertical one, blue a
    constant per frame with a dark 40-pixel checker laid over it; alpha transparent in the
    left quarter, opaque in the right quarter, a horizontal ramp between, and an opaque
    square (40 pixels, moving with ``k``) in the transparent part."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    rgba = np.empty((HEIGHT, WIDTH, 4), np.uint8)
    rgba[..., 0] = x * 255 // (WIDTH - 1)
    rgba[..., 1] = y * 255 // (HEIGHT - 1)
    checker = ((x // 40) + (y // 40) + k) % 2 == 0
    rgba[..., 2] = np.where(checker, 20, 60 + 40 * k)
    alpha = np.clip((x - WIDTH // 4) * 255 // (WIDTH // 2), 0, 255)
    square = (abs(x - (20 + 8 * k) - 20) < 20) & (abs(y - 90) < 20)
    rgba[..., 3] = np.where(square, 255, alpha)
    return rgba


def fail(message: str) -> None:
    print(f"NDI loopback: {message}", flush=True)
    raise SystemExit(1)


def find_source(ndi, name: str):
    finder = ndi.find_create_v2(ndi.FindCreate())
    deadline = time.monotonic() + DISCOVERY_S
    seen: list[str] = []
    while time.monotonic() < deadline:
        ndi.find_wait_for_sources(finder, 250)
        sources = ndi.find_get_current_sources(finder)
        seen = [s.ndi_name for s in sources]
        for source in sources:
            if source.ndi_name == name:
                return finder, source
    fail(f"discovery did not find {name!r} in {DISCOVERY_S:.0f} s (found {seen})")
    return None


def receive_one(ndi, receiver, deadline: float):
    """The next video frame as a dict, or None at the deadline."""
    while time.monotonic() < deadline:
        kind, video, _audio, metadata = ndi.recv_capture_v2(receiver, 200)
        if kind == ndi.FRAME_TYPE_VIDEO:
            got = {
                "pixels": np.array(video.data, copy=True),
                "timecode": int(video.timecode),
                "frame_rate": [int(video.frame_rate_N), int(video.frame_rate_D)],
                "metadata": video.metadata,
                "fourcc": video.FourCC.name,
                "xres": int(video.xres),
                "yres": int(video.yres),
                "line_stride": int(video.line_stride_in_bytes),
            }
            ndi.recv_free_video_v2(receiver, video)
            return got
        if kind == ndi.FRAME_TYPE_METADATA:
            ndi.recv_free_metadata(receiver, metadata)
    return None


def refusals(sender: NdiSender) -> dict[str, str]:
    """The messages of a frame of the wrong shape and of a frame sent after close."""
    found = {}
    try:
        sender.send(np.zeros((HEIGHT, WIDTH, 3), np.uint8), 0)
    except ValueError as error:
        found["wrong_shape"] = str(error)
    sender.close()
    try:
        sender.send(pattern(0), 0)
    except NdiError as error:
        found["closed"] = str(error)
    return found


def main(out: Path) -> None:
    try:
        sender = NdiSender(f"lucy-loopback-{os.getpid()}", WIDTH, HEIGHT, RATE)
    except NdiUnavailable as error:
        print(error, flush=True)
        raise SystemExit(EXIT_NO_LIBRARY) from None
    import NDIlib as ndi  # noqa: N813 (the name of the SDK examples)

    finder, source = find_source(ndi, sender.source_name())
    settings = ndi.RecvCreateV3()
    settings.color_format = ndi.RECV_COLOR_FORMAT_RGBX_RGBA  # frames with alpha as RGBA
    settings.bandwidth = ndi.RECV_BANDWIDTH_HIGHEST
    receiver = ndi.recv_create_v3(settings)
    ndi.recv_connect(receiver, source)
    if sender.connections(CONNECT_S) < 1:
        fail(f"the receiver did not connect to {source.ndi_name!r} in {CONNECT_S:.0f} s")
    sent, received = [], {}
    deadline = time.monotonic() + RECEIVE_S
    for k in range(FRAMES):
        picture = pattern(k)
        sender.send(picture, (FIRST + k).frame)
        sent.append(picture)
        got = receive_one(ndi, receiver, min(deadline, time.monotonic() + 2.0))
        if got is not None:
            received[got["timecode"]] = got
    while len(received) < FRAMES and time.monotonic() < deadline:
        got = receive_one(ndi, receiver, deadline)
        if got is not None:
            received[got["timecode"]] = got
    order = sorted(received)
    np.savez(
        out / "loopback.npz",
        sent=np.stack(sent),
        received=np.stack([received[t]["pixels"] for t in order]) if order else np.zeros(0),
    )
    frames = [{k: v for k, v in received[t].items() if k != "pixels"} for t in order]
    report = {
        "source": source.ndi_name,
        "sent_frames": [(FIRST + k).frame for k in range(FRAMES)],
        "frames_sent": sender.frames_sent,
        "received": frames,
        "refusals": refusals(sender),
    }
    (out / "loopback.json").write_text(json.dumps(report, indent=1))
    ndi.recv_destroy(receiver)
    ndi.find_destroy(finder)
    print(f"NDI loopback: sent {FRAMES}, received {len(frames)}", flush=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
    sys.stdout.flush()
    # NDI's threads are not joined at interpreter exit; the result is written.
    os._exit(0)
