"""The render node's loop (addon/blender/render_node.py) on the real bridge's stream: every
due studio frame rendered or skipped, the newest due frame next after a slow render, the
stream kept whole meanwhile, and a failing output stopped alone."""

from __future__ import annotations

import contextlib
import json
import socket
import subprocess
import sys
import time

import pytest

from ...pngread import read_png
from ...ports import sim_studio

pytestmark = pytest.mark.blender

BRIDGE = (sys.executable, "-m", "lucy_live.bridge")


def _bridge(tmp_path, port: int, seconds: float) -> subprocess.Popen:
    config = sim_studio(tmp_path, "127.0.0.1", port, camera="sim://camera?seed=1")
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "run",
            "--config",
            str(config),
            "--seconds",
            str(seconds),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


class SlowRenderer:
    """The real renderer, made slower than three studio frames (120 ms at 25 fps) by a
    sleep after each render: what a heavy scene does to a node."""

    def __init__(self, renderer, extra_s: float) -> None:
        self.renderer = renderer
        self.extra_s = extra_s

    def render(self):
        costs = self.renderer.render()
        time.sleep(self.extra_s)
        return costs

    def write(self, path):
        return self.renderer.write(path)

    def pixels(self):
        return self.renderer.pixels()


def _node(ext_module, lucy, scene, tmp_path, extra_s: float):
    live = ext_module("addon.blender.live_session")
    program = ext_module("addon.blender.program_render")
    node_module = ext_module("addon.blender.render_node")
    options = program.ProgramOptions(engine="workbench", resolution=(64, 36))
    program.setup_program_render(scene, options)
    session = live.LiveSession(lucy.name, port=0).start()
    renderer = SlowRenderer(program.ProgramRenderer(scene.name, options), extra_s)
    lines: list[str] = []
    frames = node_module.FrameFiles(tmp_path / "frames")
    broken = node_module.FrameFiles(tmp_path / "broken")
    broken.name = "broken"
    status = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the operator's end
    status.bind(("127.0.0.1", 0))
    status.settimeout(0.01)
    node = node_module.RenderNode(
        session, renderer, [frames, broken], report=lines.append, status_to=status.getsockname()
    )
    return session, node, frames, status, lines


def test_a_slow_node_renders_the_newest_due_frame_and_counts_every_frame(
    bpy, empty_scene, ext_module, tmp_path
):
    lucy = ext_module("rigs.build_lucy").build_lucy_rig(empty_scene)
    scene = bpy.context.scene
    session, node, frames, status, lines = _node(ext_module, lucy, scene, tmp_path, 0.13)
    bridge = _bridge(tmp_path, session.receiver.port, 60)
    try:
        deadline = time.monotonic() + 60
        while node.rendered < 3 and time.monotonic() < deadline:  # the stream is up
            node.step(scene)
            time.sleep(0.005)
        # A full disk, as far as this output can tell: its folder is gone, a file in its
        # place. It stops, once, with its reason; the frames output goes on.
        (tmp_path / "broken").rename(tmp_path / "broken-was")
        (tmp_path / "broken").write_text("not a folder")
        # At least 3 s, and on until 6 frames are rendered: a fixed 3 s rendered too few
        # to judge on a loaded machine (each render is over 3 frames long here).
        ran_from = time.monotonic()
        node.run(
            scene,
            40.0,
            should_stop=lambda: time.monotonic() >= ran_from + 3.0 and node.rendered >= 6,
        )
        node.close()
    finally:
        session.stop()
        bridge.terminate()
        bridge.communicate(timeout=60)
    figures = node.figures()
    datagrams = []
    with contextlib.suppress(TimeoutError):
        while True:
            datagrams.append(json.loads(status.recv(65536)))
    status.close()
    # Twice a second while it ran, and once at close with the final figures.
    assert len(datagrams) >= 6 and datagrams[-1]["format"] == "lucy-live.render-node-status"
    assert datagrams[-1]["frames_due"] == figures["frames_due"]
    assert datagrams[-1]["outputs"]["broken"] != "ok"
    assert figures["frames_due"] == figures["frames_rendered"] + figures["frames_skipped"]
    # At 25 fps with a render over 3 frames long: most frames skipped, never a backlog.
    assert figures["frames_skipped"] > figures["frames_rendered"] >= 4
    assert figures["frames_lost"] == 0 and figures["frames_received"] > 100
    rendered_frames = sorted(frames.folder.glob("*.png"))
    assert len(rendered_frames) == figures["frames_rendered"]
    # Each render after the first is of the newest due frame: 3 or 4 frames on, not 1.
    shown = sorted(set(frames.shown), key=frames.shown.index)
    assert len(frames.shown) == figures["frames_due"]  # one file per due frame, held when skipped
    labels = [p.stem for p in shown]
    gaps = [b - a for a, b in zip(_counts(labels), _counts(labels)[1:], strict=False)]
    assert min(gaps) >= 3, gaps
    assert figures["outputs"]["frames"] == "ok"
    assert str(tmp_path / "broken") in figures["outputs"]["broken"]  # the reason names it
    assert sum("output broken stopped" in line for line in lines) == 1
    assert (tmp_path / "broken").read_text() == "not a folder"
    assert read_png(rendered_frames[-1]).shape == (36, 64, 4)
    for stage in ("solve", "pose_write", "render", "output"):
        assert figures["stages_ms"][stage]["median"] is not None, stage
    # The stage is the renderer's own figure; the extra sleep shows in the latency.
    assert 130 <= figures["latency_ms"]["median"] < 2000


def _counts(labels: list[str]) -> list[int]:
    """Frame counts at 25 fps from ``HH-MM-SS-FF`` file stems."""
    counts = []
    for label in labels:
        hours, minutes, seconds, frames = (int(part) for part in label.split("-"))
        counts.append(((hours * 60 + minutes) * 60 + seconds) * 25 + frames)
    return counts


def test_frame_file_names_follow_the_timecode(ext_module):
    node = ext_module("addon.blender.render_node")
    rate = ext_module("common.timecode").Rate
    assert node.frame_file_name(25 * 3600 * 10 + 24, rate.parse("25")) == "10-00-00-24.png"
    dropped = rate.parse("29.97df")
    assert node.frame_file_name(1800, dropped, ".exr") == "00-01-00_02.exr"
