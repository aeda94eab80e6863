"""A real NDI receiver in a process of its own, for the render node's NDI test:
``python -m tests.addon.ndi_receive NAME OUT SECONDS``.

It finds the source whose name ends ``(NAME)`` (NDI names a source ``HOST (NAME)``),
connects, and keeps every video frame that arrives for SECONDS after the first one: the
pixels (RGBA) and the frame's metadata, written to ``OUT/received.npz`` and
``OUT/received.json``. Run with ``NDI_CONFIG_DIR`` naming a folder whose NDI config lists
127.0.0.1 (no mDNS daemon here). Exit 1 with the reason when nothing is found or comes.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

DISCOVERY_S = 90.0  # the node boots Blender and renders its warm-up frame first


def main(name: str, out: Path, seconds: float) -> int:
    import NDIlib as ndi  # noqa: N813 (the name of the SDK examples)

    if not ndi.initialize():
        print("NDI receive: NDIlib.initialize() failed", flush=True)
        return 1
    finder = ndi.find_create_v2(ndi.FindCreate())
    (out / "listening").write_text("")
    deadline = time.monotonic() + DISCOVERY_S
    source = None
    while source is None and time.monotonic() < deadline:
        ndi.find_wait_for_sources(finder, 250)
        for candidate in ndi.find_get_current_sources(finder):
            if candidate.ndi_name.endswith(f"({name})"):
                source = candidate
    if source is None:
        print(f"NDI receive: no source named {name!r} in {DISCOVERY_S:.0f} s", flush=True)
        return 1
    settings = ndi.RecvCreateV3()
    settings.color_format = ndi.RECV_COLOR_FORMAT_RGBX_RGBA
    settings.bandwidth = ndi.RECV_BANDWIDTH_HIGHEST
    receiver = ndi.recv_create_v3(settings)
    ndi.recv_connect(receiver, source)
    pixels, frames = [], []
    end = None
    give_up = time.monotonic() + 60.0
    while (end is None or time.monotonic() < end) and time.monotonic() < give_up:
        kind, video, _audio, metadata = ndi.recv_capture_v2(receiver, 200)
        if kind == ndi.FRAME_TYPE_VIDEO:
            pixels.append(np.array(video.data, copy=True))
            frames.append(
                {
                    "metadata": video.metadata,
                    "frame_rate": [int(video.frame_rate_N), int(video.frame_rate_D)],
                    "timecode": int(video.timecode),
                }
            )
            ndi.recv_free_video_v2(receiver, video)
            end = end or time.monotonic() + seconds
        elif kind == ndi.FRAME_TYPE_METADATA:
            ndi.recv_free_metadata(receiver, metadata)
    np.savez(out / "received.npz", pixels=np.stack(pixels) if pixels else np.zeros(0))
    (out / "received.json").write_text(json.dumps({"source": source.ndi_name, "frames": frames}))
    ndi.recv_destroy(receiver)
    ndi.find_destroy(finder)
    print(f"NDI receive: {len(frames)} frames from {source.ndi_name}", flush=True)
    return 0 if frames else 1


if __name__ == "__main__":
    status = main(sys.argv[1], Path(sys.argv[2]), float(sys.argv[3]))
    sys.stdout.flush()
    os._exit(status)  # NDI's threads are not joined at interpreter exit
