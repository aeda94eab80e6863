"""NDI output with alpha: the render node's frames as an NDI source on the network.

The library is the optional extra ``lucy-live[ndi]``: ``ndi-python`` (import name
``NDIlib``, a thin binding of the NDI SDK's C API), whose wheel bundles the NDI 6.3.2
runtime (``libndi.so``). It is imported inside :class:`NdiSender`, never at module import,
so this module loads without it and a sender made without it raises
:class:`NdiUnavailable` with one line naming the extra. Why this library and not
``cyndilib``: ``docs/program-output.md``, section NDI.

Each frame (:meth:`NdiSender.send`) is one NDI video frame:

- pixels: the render node's ``(height, width, 4)`` uint8 array, RGBA, straight alpha, top
  row first, sent as NDI's ``RGBA`` FourCC exactly as given (no conversion; a
  non-contiguous array is copied contiguous first). NDI compresses on the wire, so what a
  receiver gets back is close, not equal (``docs/program-output.md`` has the measured
  error);
- frame rate: the studio rate as the exact fraction ``frame_rate_N / frame_rate_D``
  (30000/1001 at 29.97, 25/1 at 25), progressive;
- ``timecode`` (NDI's per-frame field, int64 in 100 ns units, which NDI passes through
  untouched): :func:`ndi_timecode` of the frame, the start of the timecode frame counted
  from midnight at the exact rate, ``ceil(frame * 10**7 / fps)`` 100-ns units, so that
  :func:`frame_from_ndi_timecode` gives the frame back exactly. It counts real frames, not
  labels: at a drop-frame rate the skipped labels are not in it;
- metadata (NDI's per-frame XML): ``<lucy_live timecode="HH:MM:SS;FF" rate="29.97df"
  frame="N"/>`` (:func:`frame_metadata`, read back by :func:`parse_frame_metadata`), so a
  receiver has the SMPTE label without doing the arithmetic.

The sender does not clock video (``clock_video=False``): the render node paces its
frames by the studio clock. :meth:`NdiSender.send` is NDI's synchronous send: when it
returns NDI is done with the pixels, so the caller may reuse the array at once.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from fractions import Fraction

import numpy as np

from ...common.timecode import Rate, Timecode

NDI_PACKAGE = "ndi-python"
NDI_PACKAGE_VERSION = "6.3.2.6"
"""The pin of the extra ``lucy-live[ndi]`` (``pyproject.toml``)."""
NDI_RUNTIME_VERSION = "6.3.2"
"""The NDI runtime that wheel bundles."""
NDI_TIME_UNITS_PER_SECOND = 10_000_000
"""NDI's time fields count 100 ns units."""
METADATA_TAG = "lucy_live"
"""The XML element of a frame's metadata (:func:`frame_metadata`)."""

UNAVAILABLE = (
    "NDI output needs the optional extra: pip install 'lucy-live[ndi]' "
    f"({NDI_PACKAGE}=={NDI_PACKAGE_VERSION}, which bundles the NDI {NDI_RUNTIME_VERSION} "
    "runtime)"
)


class NdiUnavailable(RuntimeError):  # noqa: N818 (the name the render node catches)
    """The NDI library cannot be used here: not installed (the message is one line naming
    the extra), its runtime failed to load (the reason added), or NDI refused this CPU."""


class NdiError(RuntimeError):
    """NDI was there but refused: a sender it could not create, a frame sent after
    :meth:`NdiSender.close`."""


def _ndilib():
    """The ``NDIlib`` module, initialised; :class:`NdiUnavailable` when it cannot be."""
    try:
        import NDIlib
    except ImportError as error:
        if error.name == "NDIlib":
            raise NdiUnavailable(UNAVAILABLE) from None
        # Installed, but its runtime did not load (a system library it links, say).
        raise NdiUnavailable(f"{UNAVAILABLE}; importing NDIlib failed: {error}") from None
    if not NDIlib.initialize():
        raise NdiUnavailable(
            f"the NDI {NDI_RUNTIME_VERSION} runtime does not support this CPU "
            "(NDIlib.initialize() returned false)"
        )
    return NDIlib


def require_ndi() -> None:
    """Raise :class:`NdiUnavailable` (one line naming the extra) when NDI cannot be used
    here: for a caller that must find out before it starts, not at its first frame."""
    _ndilib()


def ndi_timecode(frame: int, rate: Rate) -> int:
    """NDI's ``timecode`` field for timecode frame ``frame`` (frames since midnight at
    ``rate``): the frame's start in 100 ns units, ``ceil(frame * 10**7 / rate.fps)``,
    exact integer arithmetic (29.97: frame 1 is 333667, frame 30000 is 10010000000)."""
    numerator = frame * NDI_TIME_UNITS_PER_SECOND * rate.fps.denominator
    return -(-numerator // rate.fps.numerator)


def frame_from_ndi_timecode(ticks: int, rate: Rate) -> int:
    """The timecode frame whose NDI ``timecode`` (100 ns units since midnight) is
    ``ticks``: ``floor(ticks * rate.fps / 10**7)``; the inverse of :func:`ndi_timecode`."""
    return (ticks * rate.fps.numerator) // (NDI_TIME_UNITS_PER_SECOND * rate.fps.denominator)


def frame_metadata(timecode: Timecode) -> str:
    """The per-frame NDI metadata: one XML element, ``<lucy_live timecode="01:00:00;00"
    rate="29.97df" frame="107892"/>`` (the SMPTE label, the rate's spelling, the frame
    since midnight)."""
    element = ET.Element(
        METADATA_TAG,
        {"timecode": str(timecode), "rate": str(timecode.rate), "frame": str(timecode.frame)},
    )
    return ET.tostring(element, encoding="unicode")


def parse_frame_metadata(text: str) -> Timecode:
    """The :class:`Timecode` in a frame's metadata written by :func:`frame_metadata`.
    ``ValueError`` naming what is wrong when ``text`` is not that element, or its label,
    rate and frame disagree."""
    try:
        element = ET.fromstring(text)
    except ET.ParseError as error:
        raise ValueError(f"NDI frame metadata {text!r}: not XML ({error})") from None
    if element.tag != METADATA_TAG:
        raise ValueError(f"NDI frame metadata {text!r}: expected a <{METADATA_TAG}> element")
    missing = [key for key in ("timecode", "rate", "frame") if key not in element.attrib]
    if missing:
        raise ValueError(f"NDI frame metadata {text!r}: no {', '.join(missing)} attribute")
    timecode = Timecode.parse(element.attrib["timecode"], Rate.parse(element.attrib["rate"]))
    if str(timecode.frame) != element.attrib["frame"]:
        raise ValueError(
            f"NDI frame metadata {text!r}: frame {element.attrib['frame']} is not the "
            f"label's ({timecode.frame})"
        )
    return timecode


def _check_size(what: str, value) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
        raise ValueError(f"NDI sender {what}: expected a positive int (pixels), got {value!r}")
    return value


class NdiSender:
    """One NDI source named ``name`` (others see it as ``"HOST (name)"``) sending
    ``width`` x ``height`` RGBA frames with alpha at ``rate`` (a :class:`Rate`, or its
    spelling). ``width`` must be even (NDI handles video as 4:2:2 inside).

    ``send(rgba, timecode_frame)`` sends one frame; ``connections(timeout_s)`` is how many
    receivers are connected; ``close()`` (or leaving ``with NdiSender(...) as sender:``)
    takes the source off the network. Raises :class:`NdiUnavailable` when the extra is
    missing, ``ValueError`` for a bad name or size. Not thread-safe: one thread sends.
    """

    def __init__(self, name: str, width: int, height: int, rate: Rate | str):
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"NDI sender name: expected a non-empty string, got {name!r}")
        self.width = _check_size("width", width)
        self.height = _check_size("height", height)
        if width % 2:
            raise ValueError(
                f"NDI sender width: expected an even number of pixels (NDI is 4:2:2 "
                f"inside), got {width}"
            )
        self.rate = rate if isinstance(rate, Rate) else Rate.parse(rate)
        self.name = name
        self.frames_sent = 0
        self._ndi = _ndilib()
        settings = self._ndi.SendCreate()
        settings.ndi_name = name
        settings.clock_video = False  # the render node paces by the studio clock
        settings.clock_audio = False
        self._instance = self._ndi.send_create(settings)
        if self._instance is None:
            raise NdiError(f"NDI could not create a sender named {name!r}")
        self._frame = self._ndi.VideoFrameV2()
        self._frame.frame_rate_N = self.rate.fps.numerator
        self._frame.frame_rate_D = self.rate.fps.denominator
        self._frame.frame_format_type = self._ndi.FRAME_FORMAT_TYPE_PROGRESSIVE
        self._frame.picture_aspect_ratio = width / height

    @property
    def frame_rate(self) -> Fraction:
        """The frame rate every frame carries (frames per second, exact)."""
        return self.rate.fps

    @property
    def closed(self) -> bool:
        return self._instance is None

    def source_name(self) -> str:
        """The full NDI source name receivers find (``"HOST (name)"``)."""
        self._check_open()
        return self._ndi.send_get_source_name(self._instance).ndi_name

    def connections(self, timeout_s: float = 0.0) -> int:
        """Receivers connected now; waits up to ``timeout_s`` seconds for the first."""
        self._check_open()
        return self._ndi.send_get_no_connections(self._instance, max(0, round(timeout_s * 1000)))

    def send(self, rgba: np.ndarray, timecode_frame: int) -> None:
        """Send one frame: ``rgba`` a ``(height, width, 4)`` uint8 array (RGBA, straight
        alpha, top row first), ``timecode_frame`` its timecode as frames since midnight at
        the sender's rate (wrapped into the timecode day). Carried as NDI's ``timecode``
        (:func:`ndi_timecode`) and the frame's metadata (:func:`frame_metadata`)."""
        self._check_open()
        pixels = self._checked_pixels(rgba)
        timecode = Timecode(timecode_frame, self.rate)
        frame = self._frame
        frame.data = pixels
        frame.FourCC = self._ndi.FOURCC_VIDEO_TYPE_RGBA
        frame.line_stride_in_bytes = self.width * 4
        frame.timecode = ndi_timecode(timecode.frame, self.rate)
        frame.metadata = frame_metadata(timecode)
        self._ndi.send_send_video_v2(self._instance, frame)
        self.frames_sent += 1

    def _checked_pixels(self, rgba) -> np.ndarray:
        expected = (self.height, self.width, 4)
        if not isinstance(rgba, np.ndarray):
            raise ValueError(
                f"NDI frame: expected a numpy array {expected} uint8 RGBA, got "
                f"{type(rgba).__name__}"
            )
        if rgba.shape != expected or rgba.dtype != np.uint8:
            raise ValueError(
                f"NDI frame: expected shape {expected} uint8 RGBA (the sender's "
                f"{self.width}x{self.height}), got shape {rgba.shape} {rgba.dtype}"
            )
        return np.ascontiguousarray(rgba)

    def _check_open(self) -> None:
        if self._instance is None:
            raise NdiError(f"NDI sender {self.name!r} is closed")

    def close(self) -> None:
        """Take the source off the network (idempotent)."""
        instance, self._instance = self._instance, None
        if instance is not None:
            self._ndi.send_destroy(instance)

    def __enter__(self) -> NdiSender:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


__all__ = [
    "METADATA_TAG",
    "NDI_PACKAGE",
    "NDI_PACKAGE_VERSION",
    "NDI_RUNTIME_VERSION",
    "NDI_TIME_UNITS_PER_SECOND",
    "UNAVAILABLE",
    "NdiError",
    "NdiSender",
    "NdiUnavailable",
    "frame_from_ndi_timecode",
    "frame_metadata",
    "ndi_timecode",
    "parse_frame_metadata",
]
