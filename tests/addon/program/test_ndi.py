"""NDI output with alpha (``addon/program/ndi.py``): a real sender and a real receiver of
the same library on loopback (``ndi_loopback.py``, in a process of its own with an NDI
config listing 127.0.0.1), the timecode arithmetic, and the one line a missing extra gives.

Tolerances, measured here (ndi-python 6.3.2.6, NDI 6.3.2, 320x180 RGBA, the patterns of
``ndi_loopback.pattern``: ramps, a checker, transparent, ramped and opaque alpha, and the
same every run): NDI compresses, so RGB came back within 14 levels (mean 2.3, at most 2.9
in one frame) and alpha within 4 levels (96.6% of pixels exact; 99.8% where the alpha is
flat over a 9x9 neighbourhood, the fully transparent and opaque areas). The test holds
RGB to 24 levels (mean 4 per frame) and alpha, tighter, to 6 levels, 95% exact, 99% where
flat.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from lucy_live.addon.program.ndi import (
    UNAVAILABLE,
    NdiSender,
    frame_from_ndi_timecode,
    frame_metadata,
    ndi_timecode,
    parse_frame_metadata,
)
from lucy_live.common.timecode import Rate, Timecode

from ...conftest import REPO
from .ndi_loopback import EXIT_NO_LIBRARY, FIRST, FRAMES, HEIGHT, RATE, WIDTH

RGB_MAX, RGB_MEAN = 24, 4.0
ALPHA_MAX, ALPHA_EXACT, ALPHA_FLAT_EXACT = 6, 0.95, 0.99
LOOPBACK_TIMEOUT_S = 60


@pytest.fixture(scope="module")
def loopback(tmp_path_factory):
    """What the loopback process sent and received: (report dict, sent, received)."""
    out = tmp_path_factory.mktemp("ndi")
    config = out / "config"
    config.mkdir()
    (config / "ndi-config.v1.json").write_text(
        json.dumps({"ndi": {"networks": {"ips": "127.0.0.1"}}})
    )
    child = subprocess.run(
        [sys.executable, "-m", "tests.addon.program.ndi_loopback", str(out)],
        cwd=REPO,
        env=dict(os.environ, NDI_CONFIG_DIR=str(config)),
        capture_output=True,
        text=True,
        timeout=LOOPBACK_TIMEOUT_S,
        check=False,
    )
    if child.returncode == EXIT_NO_LIBRARY:
        pytest.skip(f"the NDI library does not import here: {child.stdout.strip()}")
    assert child.returncode == 0, child.stdout[-3000:] + child.stderr[-3000:]
    arrays = np.load(out / "loopback.npz")
    report = json.loads((out / "loopback.json").read_text())
    return report, arrays["sent"], arrays["received"]


def test_every_frame_comes_back_with_its_rate_timecode_and_label(loopback):
    report, _sent, _received = loopback
    frames = report["received"]
    expected = [(FIRST + k).frame for k in range(FRAMES)]
    assert report["sent_frames"] == expected and report["frames_sent"] == FRAMES
    assert [frame_from_ndi_timecode(f["timecode"], RATE) for f in frames] == expected  # 0 lost
    for k, frame in enumerate(frames):
        assert frame["frame_rate"] == [30000, 1001]
        assert frame["timecode"] == ndi_timecode(expected[k], RATE)
        assert parse_frame_metadata(frame["metadata"]) == FIRST + k
        assert f'timecode="{FIRST + k}"' in frame["metadata"]
        assert (frame["xres"], frame["yres"], frame["line_stride"]) == (WIDTH, HEIGHT, WIDTH * 4)
        assert frame["fourcc"] == "FOURCC_VIDEO_TYPE_RGBA"
    assert str(FIRST + 4) == "01:00:00;04"


def _flat_alpha(alpha: np.ndarray, radius: int = 4) -> np.ndarray:
    """Pixels whose alpha is the same over their (2r+1)^2 neighbourhood."""
    padded = np.pad(alpha, [(0, 0), (radius, radius), (radius, radius)], mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, (2 * radius + 1,) * 2, (1, 2))
    return windows.max(axis=(-1, -2)) == windows.min(axis=(-1, -2))


def test_pixels_and_alpha_come_back_within_the_stated_tolerances(loopback):
    _report, sent, received = loopback
    assert received.shape == sent.shape == (FRAMES, HEIGHT, WIDTH, 4)
    error = np.abs(received.astype(int) - sent.astype(int))
    rgb, alpha = error[..., :3], error[..., 3]
    assert rgb.max() <= RGB_MAX
    assert max(rgb[k].mean() for k in range(FRAMES)) <= RGB_MEAN
    assert alpha.max() <= ALPHA_MAX
    assert (alpha == 0).mean() >= ALPHA_EXACT
    assert (alpha[_flat_alpha(sent[..., 3])] == 0).mean() >= ALPHA_FLAT_EXACT
    # The alpha is the frame's, not a constant: transparent, ramped and opaque came back.
    assert received[..., 3].min() <= ALPHA_MAX and received[..., 3].max() >= 255 - ALPHA_MAX
    # Each frame is its own picture (the blue and the square move with k).
    assert all((received[k] != received[k + 1]).any() for k in range(FRAMES - 1))


def test_a_bad_frame_and_a_closed_sender_are_refused_by_name(loopback):
    refusals = loopback[0]["refusals"]
    assert refusals["wrong_shape"] == (
        f"NDI frame: expected shape ({HEIGHT}, {WIDTH}, 4) uint8 RGBA (the sender's "
        f"{WIDTH}x{HEIGHT}), got shape ({HEIGHT}, {WIDTH}, 3) uint8"
    )
    assert (
        refusals["closed"].startswith("NDI sender 'lucy-loopback-")
        and "is closed" in (refusals["closed"])
    )


@pytest.mark.parametrize("rate", list(Rate))
def test_the_ndi_timecode_is_the_frame_start_in_100_ns_and_gives_the_frame_back(rate):
    last = rate.frames_per_day - 1
    for frame in (0, 1, 2, 29, 30, 1799, 1800, 17982, 107892, last):
        ticks = ndi_timecode(frame, rate)
        assert frame_from_ndi_timecode(ticks, rate) == frame
        assert frame_from_ndi_timecode(ticks - 1, rate) == frame - 1  # the first tick
        # The frame's start in ns (common/timecode), rounded up to 100 ns.
        assert ticks == -(-rate.frame_start_ns(frame) // 100)


def test_ndi_timecodes_worked_out():
    assert ndi_timecode(1, Rate.FPS_29_97_DF) == 333_667  # 1001/30000 s = 333666.67 x 100 ns
    assert ndi_timecode(30_000, Rate.FPS_29_97_NDF) == 10_010_000_000  # 1001 s
    assert ndi_timecode(25 * 3600, Rate.FPS_25) == 36_000_000_000  # 01:00:00:00 at 25
    assert ndi_timecode(FIRST.frame, RATE) == 35_999_964_000  # 01:00:00;00: 3599.9964 s


def test_frame_metadata_round_trips_and_names_what_is_wrong():
    timecode = Timecode.parse("10:00:00;02", Rate.FPS_59_94_DF)
    text = frame_metadata(timecode)
    assert text == f'<lucy_live timecode="10:00:00;02" rate="59.94df" frame="{timecode.frame}" />'
    assert parse_frame_metadata(text) == timecode
    with pytest.raises(ValueError, match=r"expected a <lucy_live> element"):
        parse_frame_metadata('<other timecode="10:00:00;02"/>')
    with pytest.raises(ValueError, match=r"no rate, frame attribute"):
        parse_frame_metadata('<lucy_live timecode="10:00:00;02"/>')
    with pytest.raises(ValueError, match=r"not XML"):
        parse_frame_metadata("10:00:00;02")
    with pytest.raises(ValueError, match=r"frame 7 is not the label's"):
        parse_frame_metadata('<lucy_live timecode="00:00:00:01" rate="25" frame="7"/>')


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("", 320, 180, "25"), "NDI sender name: expected a non-empty string, got ''"),
        (("p", 0, 180, "25"), "NDI sender width: expected a positive int (pixels), got 0"),
        (("p", 320, 18.5, "25"), "NDI sender height: expected a positive int (pixels), got 18.5"),
        (("p", 321, 180, "25"), "NDI sender width: expected an even number of pixels"),
    ],
)
def test_a_bad_name_or_size_is_refused_before_ndi_loads(args, message):
    with pytest.raises(ValueError) as refused:
        NdiSender(*args)
    assert str(refused.value).startswith(message)


# A Python without the extra: NDIlib is looked for everywhere but this environment's
# site-packages (PathFinder over the rest of sys.path), as tests/test_extension_package.py
# hides pyserial. BROKEN_RUNTIME instead makes the import fail as a missing system library
# of libndi.so does.
HIDE_VENV_NDI = """
import importlib.abc, importlib.machinery, os, sys, sysconfig
VENV_SITE = os.path.realpath(sysconfig.get_paths()["purelib"])
BROKEN_RUNTIME = {broken!r}
class WithoutTheExtra(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name != "NDIlib":
            return None
        if BROKEN_RUNTIME:
            raise ImportError(
                "libavahi-client.so.3: cannot open shared object file", name="NDIlib.NDIlib")
        search = [p for p in sys.path if os.path.realpath(p) != VENV_SITE]
        spec = importlib.machinery.PathFinder.find_spec(name, search)
        if spec is None:
            raise ModuleNotFoundError("No module named 'NDIlib'", name=name)
        return spec
sys.meta_path.insert(0, WithoutTheExtra())
import lucy_live.addon.program.ndi as ndi
assert "NDIlib" not in sys.modules  # importing the module never needs the library
try:
    ndi.NdiSender("program", 320, 180, "29.97df")
except ndi.NdiUnavailable as error:
    print(error)
else:
    raise SystemExit("made a sender without the library")
"""


def _without_the_extra(broken: bool) -> str:
    child = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(HIDE_VENV_NDI.format(broken=broken))],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert child.returncode == 0, child.stdout + child.stderr
    return child.stdout


def test_without_the_extra_one_line_names_it():
    out = _without_the_extra(broken=False)
    assert out == UNAVAILABLE + "\n"
    assert out.startswith(
        "NDI output needs the optional extra: pip install 'lucy-live[ndi]' (ndi-python==6.3.2.6"
    )


def test_a_runtime_that_does_not_load_says_why_on_the_same_line():
    out = _without_the_extra(broken=True)
    assert out == (
        f"{UNAVAILABLE}; importing NDIlib failed: "
        "libavahi-client.so.3: cannot open shared object file\n"
    )
