"""SMPTE timecode for the studio clock (SMPTE ST 12-1): exact rates, frame numbers,
``HH:MM:SS:FF`` labels and nanosecond instants, in pure standard-library arithmetic.

Units. A *frame* (or frame number, frame count) is an ``int`` counting frames since
midnight at the exact rate; an *instant* is an ``int`` of nanoseconds since midnight (or,
for :meth:`Timecode.from_unix_ns`, since the Unix epoch, of which only the time of day in
UTC is used). Rates are :class:`fractions.Fraction` frames per second, so no float
rounding creeps in over a day: 29.97 is exactly 30000/1001, never 29.97.

Drop-frame, briefly. NTSC-derived rates run at 1000/1001 of their *nominal* rate (30, 60,
24), but timecode labels count as if at the nominal rate, so a non-drop label falls behind
the clock on the wall by 3.6 s an hour. Drop-frame timecode skips some *labels* (never
pictures) to keep up: at 29.97 DF the labels ``;00`` and ``;01`` of the first second of
every minute are skipped, except in minutes divisible by ten (2 x 54 = 108 labels an
hour, 3.6 s at 30); at 59.94 DF ``;00`` to ``;03`` are skipped by the same rule. Between
drops the label falls up to 2 frames (4 at 59.94) behind the clock and each drop catches
up; what remains is the label running 3.6 ms an hour ahead, 86.4 ms (2.6 frames) by the
end of a day. A ``;`` before the frames marks a drop-frame label (``00:01:00;02``); ``:``
a non-drop one. 23.976 has no drop-frame form (its labels count at 24 and drift like
29.97 NDF).

Rates and separators. A rate is one of the ten members of :class:`Rate`, parsed from text
by :meth:`Rate.parse` in these spellings: ``23.976 24 25 29.97df 29.97ndf 30 50 59.94df
59.94ndf 60`` (case and surrounding space do not matter). The bare family names ``29.97``
and ``59.94`` mean non-drop on their own; given to :meth:`Timecode.parse` with a label,
the label's separator decides instead (``;`` drop-frame, ``:`` non-drop). A rate that
names its form (a :class:`Rate`, or ``29.97df``/``29.97ndf``...) and a label whose
separator says the other form are an error, as is a ``;`` at a rate with no drop-frame.

A day wraps. A :class:`Timecode` holds a frame number within one timecode day,
``0 <= frame < rate.frames_per_day`` (the number of labels from ``00:00:00:00`` to the last
frame of ``23:59:59``); any other count given to it is taken modulo that, so a count one
past the last frame of the day is ``00:00:00:00`` again and ``-1`` is the last frame of
the day before. Arithmetic (``tc + frames``) wraps the same way.

Clock and label. :meth:`Timecode.from_ns` gives the frame *containing* an instant: the
count of whole frames elapsed at the exact rate, ``floor(t * rate)``, then labelled. The
frame count is real elapsed frames; the label is the DF/NDF label of that count, so at
29.97 NDF the label at 23:59:59.000 wall time reads 23:58:32:20 (86.3 s behind), and at
29.97 DF it reads 23:59:59;02. A time of day restarts the count at real midnight, so
at the 1000/1001 rates the labels jump there: at NDF from about 23:58:33 back to
``00:00:00:00``; at DF a real day holds slightly more frames than a timecode day
(2589410.6 against 2589408 at 29.97 DF), so the last frames before real midnight (3 at
29.97 DF, 6 at 59.94 DF) already wrap to ``00:00:00;00`` upwards, and come again after.
:meth:`Rate.frame_start_ns` goes back: the first whole nanosecond of a frame.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from enum import Enum
from fractions import Fraction

NS_PER_SECOND = 1_000_000_000
SECONDS_PER_DAY = 86_400
NS_PER_DAY = SECONDS_PER_DAY * NS_PER_SECOND

TIMECODE_FORM = "HH:MM:SS:FF, or HH:MM:SS;FF at a drop-frame rate (two digits each)"
_TIMECODE = re.compile(r"([0-9]{2}):([0-9]{2}):([0-9]{2})([:;])([0-9]{2})")


class TimecodeError(ValueError):
    """A rate or timecode that is not one of the allowed forms (the form is in the
    message, with the value)."""


class Rate(Enum):
    """The studio's frame rates: an exact rate (frames per second, a Fraction) and whether
    its labels are drop-frame. ``str(rate)`` is its spelling for :meth:`parse`."""

    FPS_23_976 = ("23.976", Fraction(24000, 1001), False)
    FPS_24 = ("24", Fraction(24), False)
    FPS_25 = ("25", Fraction(25), False)
    FPS_29_97_DF = ("29.97df", Fraction(30000, 1001), True)
    FPS_29_97_NDF = ("29.97ndf", Fraction(30000, 1001), False)
    FPS_30 = ("30", Fraction(30), False)
    FPS_50 = ("50", Fraction(50), False)
    FPS_59_94_DF = ("59.94df", Fraction(60000, 1001), True)
    FPS_59_94_NDF = ("59.94ndf", Fraction(60000, 1001), False)
    FPS_60 = ("60", Fraction(60), False)

    def __init__(self, spelling: str, fps: Fraction, drop_frame: bool):
        self.spelling = spelling
        self.fps = fps  # exact frames per second
        self.drop_frame = drop_frame
        # Derived once per rate (every stamped frame builds a Timecode, which reads them).
        self.nominal = round(fps)
        """Frames per second that the labels count (FF runs ``0 .. nominal - 1``): 30 at
        29.97, 24 at 23.976."""
        self.dropped_per_minute = self.nominal // 15 if drop_frame else 0
        """Labels skipped at the start of each minute not divisible by ten (frames): 2 at
        29.97 DF, 4 at 59.94 DF, 0 at a non-drop rate."""
        minutes_that_drop = 24 * 60 - 24 * 6
        self.frames_per_day = (
            self.nominal * SECONDS_PER_DAY - self.dropped_per_minute * minutes_that_drop
        )
        """Labels (frames) from ``00:00:00:00`` to the last frame of ``23:59:59``: where a
        frame count wraps."""
        self.frame_ns = NS_PER_SECOND * fps.denominator / fps.numerator
        """One frame's length in ns (float: not a whole number at 23.976, 29.97, 59.94)."""

    def __str__(self) -> str:
        return self.spelling

    def frame_at_ns(self, ns: int) -> int:
        """The frame containing instant ``ns`` (nanoseconds since midnight): whole frames
        elapsed at the exact rate, ``floor(ns * fps / 1e9)``, not wrapped at midnight."""
        _require_int(ns, "instant (ns)")
        return (ns * self.fps.numerator) // (self.fps.denominator * NS_PER_SECOND)

    def frame_start_ns(self, frame: int) -> int:
        """The first whole nanosecond of frame number ``frame`` (nanoseconds since
        midnight; the exact start ``frame / fps`` rounded up), so that
        ``frame_at_ns(frame_start_ns(f)) == f`` and the nanosecond before is in ``f - 1``.
        Not wrapped: a count past a day gives an instant past a day."""
        _require_int(frame, "frame")
        numerator = frame * self.fps.denominator * NS_PER_SECOND
        return -(-numerator // self.fps.numerator)

    @classmethod
    def parse(cls, text: str) -> Rate:
        """The rate spelled ``text`` (see the module docstring); bare ``29.97`` and
        ``59.94`` are non-drop here."""
        rate, _family = _parse_rate(text)
        return rate


RATE_FORMS = (
    "23.976, 24, 25, 29.97df, 29.97ndf, 29.97 (non-drop unless the timecode has ';'), "
    "30, 50, 59.94df, 59.94ndf, 59.94 (likewise), 60"
)
_BY_SPELLING = {rate.spelling: rate for rate in Rate}
# A family spelled without df/ndf: non-drop alone, the separator decides beside a label.
_FAMILIES = {
    "29.97": (Rate.FPS_29_97_NDF, Rate.FPS_29_97_DF),
    "59.94": (Rate.FPS_59_94_NDF, Rate.FPS_59_94_DF),
}


def _parse_rate(text: str) -> tuple[Rate, bool]:
    """``(rate, whether text was a bare family name)``."""
    if isinstance(text, Rate):
        return text, False
    if not isinstance(text, str):
        raise TimecodeError(f"rate {text!r} is not supported: expected one of {RATE_FORMS}")
    key = text.strip().lower()
    if key in _FAMILIES:
        return _FAMILIES[key][0], True
    if key in _BY_SPELLING:
        return _BY_SPELLING[key], False
    raise TimecodeError(f"rate {text!r} is not supported: expected one of {RATE_FORMS}")


def _require_int(value, what: str) -> None:
    # bool is an int to Python but never a frame count; a float would bring back rounding.
    if not isinstance(value, int) or isinstance(value, bool):
        raise TypeError(f"{what} must be an int, not {type(value).__name__} {value!r}")


@dataclass(frozen=True)
class Timecode:
    """A frame of the studio day at a rate: ``frame`` is the frame number since midnight
    (frames, ``0 <= frame < rate.frames_per_day``; any other int is wrapped into the day,
    see the module docstring), ``rate`` a :class:`Rate`. ``str()`` is the label,
    ``HH:MM:SS:FF`` or ``HH:MM:SS;FF`` at a drop-frame rate.

    ``tc + n`` and ``tc - n`` move by ``n`` frames (wrapping at midnight); ``a - b`` of
    two timecodes at one rate is ``a.frame - b.frame`` in frames (within the day, not
    wrapped; negative when ``a`` is earlier). Timecodes at one rate order by frame;
    comparing or subtracting two rates is an error.
    """

    frame: int
    rate: Rate

    def __post_init__(self):
        _require_int(self.frame, "frame")
        if not isinstance(self.rate, Rate):
            raise TypeError(f"rate must be a Rate, not {type(self.rate).__name__}")
        object.__setattr__(self, "frame", self.frame % self.rate.frames_per_day)

    # -- labels ----------------------------------------------------------------------

    @property
    def fields(self) -> tuple[int, int, int, int]:
        """``(hours, minutes, seconds, frames)`` of the label."""
        rate = self.rate
        label = self.frame  # labels counted at the nominal rate, drops put back
        drop = rate.dropped_per_minute
        if drop:
            per_minute = rate.nominal * 60  # labels in a minute that drops none
            per_ten = per_minute * 10 - drop * 9  # frames in ten minutes
            tens, within = divmod(label, per_ten)
            # The first minute of each ten drops nothing; each later one drops `drop`.
            minutes_dropped = (
                0 if within < per_minute else 1 + (within - per_minute) // (per_minute - drop)
            )
            label += drop * (9 * tens + minutes_dropped)
        seconds, ff = divmod(label, rate.nominal)
        minutes, ss = divmod(seconds, 60)
        hh, mm = divmod(minutes, 60)
        return hh, mm, ss, ff

    def __str__(self) -> str:
        hh, mm, ss, ff = self.fields
        separator = ";" if self.rate.drop_frame else ":"
        return f"{hh:02d}:{mm:02d}:{ss:02d}{separator}{ff:02d}"

    @classmethod
    def from_fields(cls, hh: int, mm: int, ss: int, ff: int, rate: Rate | str) -> Timecode:
        """The frame labelled ``HH:MM:SS:FF`` (or ``;FF``) at ``rate`` (a :class:`Rate` or
        its spelling). Errors name the label: a field out of range, or a label drop-frame
        skips."""
        rate = _parse_rate(rate)[0]
        fields = ((hh, "hours HH", 23), (mm, "minutes MM", 59), (ss, "seconds SS", 59))
        fields += ((ff, "frames FF", rate.nominal - 1),)
        for value, name, _top in fields:
            _require_int(value, name)
        separator = ";" if rate.drop_frame else ":"
        text = f"{hh:02d}:{mm:02d}:{ss:02d}{separator}{ff:02d}"
        for value, name, top in fields:
            if not 0 <= value <= top:
                form = f"HH:MM:SS{separator}FF"
                raise TimecodeError(
                    f"timecode {text} at {rate}: {name} {value} is out of range "
                    f"(expected {name.split()[-1]} 00..{top:02d} in {form})"
                )
        drop = rate.dropped_per_minute
        if drop and ss == 0 and ff < drop and mm % 10:
            raise TimecodeError(
                f"timecode {text} does not exist at {rate}: drop-frame skips frames "
                f";00..;{drop - 1:02d} at the start of every minute not divisible by 10 "
                f"(this minute starts at {hh:02d}:{mm:02d}:00;{drop:02d})"
            )
        minutes = 60 * hh + mm
        label = (60 * minutes + ss) * rate.nominal + ff
        return cls(label - drop * (minutes - minutes // 10), rate)

    @classmethod
    def parse(cls, text: str, rate: Rate | str) -> Timecode:
        """The timecode ``HH:MM:SS:FF`` or ``HH:MM:SS;FF`` at ``rate`` (a :class:`Rate` or
        its spelling). With a bare ``29.97`` or ``59.94`` the separator picks drop-frame
        (``;``) or non-drop (``:``); otherwise it must agree with the rate."""
        rate, family = _parse_rate(rate)
        match = _TIMECODE.fullmatch(text) if isinstance(text, str) else None
        if match is None:
            raise TimecodeError(f"{text!r} is not a timecode: expected {TIMECODE_FORM}")
        hh, mm, ss, separator, ff = match.groups()
        drop_label = separator == ";"
        if family:
            rate = _FAMILIES[_family_name(rate)][drop_label]
        elif drop_label and not rate.drop_frame:
            hint = (
                f"or give the rate as {_drop_twin(rate)}"
                if _drop_twin(rate)
                else f"{rate} has no drop-frame form"
            )
            raise TimecodeError(
                f"timecode {text!r} has ';' (drop-frame) but {rate} is non-drop: "
                f"expected HH:MM:SS:FF ({hint})"
            )
        elif rate.drop_frame and not drop_label:
            raise TimecodeError(
                f"timecode {text!r} has ':' (non-drop) but {rate} is drop-frame: "
                f"expected HH:MM:SS;FF (or give the rate as {_drop_twin(rate)})"
            )
        return cls.from_fields(int(hh), int(mm), int(ss), int(ff), rate)

    # -- clock -----------------------------------------------------------------------

    @classmethod
    def from_ns(cls, ns: int, rate: Rate | str) -> Timecode:
        """The frame containing instant ``ns`` (int nanoseconds since midnight): frame
        ``floor(ns * fps / 1e9)`` at the exact rate, wrapped into the timecode day."""
        rate = _parse_rate(rate)[0]
        return cls(rate.frame_at_ns(ns), rate)

    @classmethod
    def from_unix_ns(cls, unix_ns: int, rate: Rate | str) -> Timecode:
        """The frame containing the UTC time of day of ``unix_ns`` (int nanoseconds since
        the Unix epoch, as ``time.time_ns()`` gives; Unix time has no leap seconds, so a
        day is always 86400 s)."""
        _require_int(unix_ns, "instant (ns)")
        return cls.from_ns(unix_ns % NS_PER_DAY, rate)

    def start_ns(self) -> int:
        """The first whole nanosecond of this frame (nanoseconds since midnight)."""
        return self.rate.frame_start_ns(self.frame)

    # -- arithmetic and order ----------------------------------------------------------

    def __add__(self, frames: int) -> Timecode:
        if not isinstance(frames, int) or isinstance(frames, bool):
            return NotImplemented
        return Timecode(self.frame + frames, self.rate)

    __radd__ = __add__

    def __sub__(self, other):
        if isinstance(other, Timecode):
            return self._same_rate(other, "-").frame - other.frame
        if not isinstance(other, int) or isinstance(other, bool):
            return NotImplemented
        return Timecode(self.frame - other, self.rate)

    def _same_rate(self, other: Timecode, operation: str) -> Timecode:
        if other.rate is not self.rate:
            raise TimecodeError(
                f"{self} at {self.rate} {operation} {other} at {other.rate}: "
                "timecodes at different rates (convert one first)"
            )
        return self

    def __lt__(self, other):
        if not isinstance(other, Timecode):
            return NotImplemented
        return self._same_rate(other, "<").frame < other.frame

    def __le__(self, other):
        if not isinstance(other, Timecode):
            return NotImplemented
        return self._same_rate(other, "<=").frame <= other.frame

    def __gt__(self, other):
        if not isinstance(other, Timecode):
            return NotImplemented
        return self._same_rate(other, ">").frame > other.frame

    def __ge__(self, other):
        if not isinstance(other, Timecode):
            return NotImplemented
        return self._same_rate(other, ">=").frame >= other.frame


def _family_name(rate: Rate) -> str:
    return rate.spelling.removesuffix("ndf").removesuffix("df")


def _drop_twin(rate: Rate) -> str | None:
    """The spelling of the same exact rate in the other form, if there is one."""
    for other in Rate:
        if other.fps == rate.fps and other.drop_frame != rate.drop_frame:
            return other.spelling
    return None


@functools.lru_cache(maxsize=64)
def _frames_ns(rate: Rate, frames: Fraction | float | int) -> int:
    """``frames`` frames at ``rate`` in ns, rounded to the nearest (exact arithmetic)."""
    return round(Fraction(frames) * NS_PER_SECOND / rate.fps)


@dataclass(frozen=True)
class FrameGrid:
    """The studio's frame clock on the studio time line: timecode frame ``anchor_frame``
    (a frame count, not wrapped) starts at the studio instant ``anchor_ns`` (int ns since
    the Unix epoch, the realtime clock every machine keeps on PTP or NTP), and frames follow
    at ``rate``. The bridge announces its grid; a receiver on any machine then knows which
    studio frame any instant lies in and when that frame starts, with integer arithmetic
    only, so two machines given the same grid agree to the nanosecond.

    Time of day: ``anchor_ns`` is the bridge's local midnight and ``anchor_frame`` 0.
    Free run: the instant the bridge started and the start timecode's frame.
    """

    rate: Rate
    anchor_ns: int
    anchor_frame: int = 0

    def __post_init__(self):
        if not isinstance(self.rate, Rate):
            raise TypeError(f"rate must be a Rate, not {type(self.rate).__name__}")
        _require_int(self.anchor_ns, "anchor_ns")
        _require_int(self.anchor_frame, "anchor_frame")

    def frame_at(self, studio_ns: int) -> int:
        """The frame count (``anchor_frame`` + whole frames since the anchor) containing
        studio instant ``studio_ns`` (ns since the Unix epoch)."""
        return self.anchor_frame + self.rate.frame_at_ns(studio_ns - self.anchor_ns)

    def start_ns(self, frame: int) -> int:
        """The studio instant (ns since the Unix epoch) frame count ``frame`` starts at:
        its first whole nanosecond, so ``frame_at(start_ns(f)) == f``."""
        return self.anchor_ns + self.rate.frame_start_ns(frame - self.anchor_frame)

    def instant_ns(self, frame: int, frames_before: Fraction | float | int = 0) -> int:
        """The studio instant (ns) ``frames_before`` frames (fractional allowed) before the
        start of frame count ``frame``: :meth:`start_ns` minus the delay rounded to the
        nearest ns. Integers only (the delay's ns computed once per value), so the same
        integer on every machine for the same arguments, and cheap enough for every tick."""
        return self.start_ns(frame) - _frames_ns(self.rate, frames_before)

    def timecode(self, frame: int) -> Timecode:
        """The label of frame count ``frame`` (wrapped into the day)."""
        return Timecode(frame, self.rate)

    @property
    def frame_ns(self) -> float:
        """One frame's length in ns (not a whole number at 23.976, 29.97 and 59.94)."""
        return self.rate.frame_ns

    def to_dict(self) -> dict:
        """As JSON-able values (the bridge's status datagram, ``"grid"``)."""
        return {
            "rate": self.rate.spelling,
            "anchor_ns": self.anchor_ns,
            "anchor_frame": self.anchor_frame,
        }

    @classmethod
    def from_dict(cls, table: dict, where: str = "grid") -> FrameGrid:
        """From :meth:`to_dict`'s form; :class:`TimecodeError` naming ``where`` and the
        field when it is not that form."""
        if not isinstance(table, dict):
            raise TimecodeError(f"{where}: expected a table with rate, anchor_ns, anchor_frame")
        rate = Rate.parse(str(table.get("rate")))
        values = []
        for key in ("anchor_ns", "anchor_frame"):
            value = table.get(key)
            if not isinstance(value, int) or isinstance(value, bool):
                raise TimecodeError(f"{where}.{key}: expected an integer, got {value!r}")
            values.append(value)
        return cls(rate, values[0], values[1])
