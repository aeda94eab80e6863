"""An OpenTimelineIO timeline of a session's takes (``lucy takes --otio FILE.otio``), so
that an editor conforms the CG to the camera's recordings by timecode.

No bpy here, and ``opentimelineio`` is imported inside the functions that need it: the
``lucy`` command has it (``pyproject.toml``), the Blender extension never loads this module.

The timeline, in frames at the takes' timecode rate (``RationalTime(frames, fps)``, fps the
exact rate as a float, 29.97 as 30000/1001):

- ``global_start_time``: the first take's first timecode frame (frames since midnight), so
  that track time 0 is that timecode and track time t is timecode ``start + t``: the
  track's time is the studio's timecode;
- one video track of clips in timecode order, a :class:`Gap` before each clip that fills
  the time from the previous clip's end (or the timeline's start) to its start timecode. A
  take whose timecode overlaps one already placed (two recorders of one performance, or a
  free-run start used twice) goes on the first track with room, a second track made when
  none has;
- each clip named by its take's file stem, ``source_range`` from the take's first timecode
  frame for :attr:`.take_list.TakeInfo.timecode_frames` frames (the timecode frames it
  spans, not its frames at the bridge's rate: 51 at 25 for a 2 s take of 60 Hz frames),
  a :class:`ExternalReference` to the take file (``file://`` URL, the same
  ``available_range``), and ``metadata["lucy_live"]`` (slate, take file, timecode labels
  and rate, frames, wire versions, performers). ``lucy bake`` at the timecode rate keys
  the same first frame (``bake.first_key_frame``) and, from the capture span, the same
  count or (a last frame captured late in its timecode frame) one less.

The media reference is the take: it is what exists when the takes are listed and it names
the performance; a bake or a render has no name tied to its take (``lucy bake --out``,
``lucy render --video`` are the user's), and an editor relinks a clip to its render by the
clip's name and source timecode, which the timeline holds.

OTIO keeps no drop-frame flag: ``to_timecode(rate)`` infers drop-frame labels at 29.97 and
59.94. The timeline's ``metadata["lucy_live"]`` says ``"timecode_rate"`` (``"29.97ndf"``)
and ``"drop_frame"``; a non-drop session reads its labels back with
``to_timecode(rate, drop_frame=False)``.

Takes are ordered by their timecode of day: a session recorded through midnight puts
the takes after it first (write one timeline for each side of midnight).

Refused (:class:`TimelineError`, nothing written), so that a timeline that exists holds
every take it was given: a take without timecode (recorded before wire v2), takes at more
than one timecode rate (an edit runs at one rate: give one rate's takes at a time), no takes.
"""

from __future__ import annotations

from pathlib import Path

from ..common.timecode import Rate
from .take_list import TakeInfo

OTIO_VERSION = "0.18.1"
"""The opentimelineio release the project pins (``pyproject.toml``)."""


CLIP_METADATA = ("slate", "timecode_start", "timecode_end", "timecode_rate", "timecode_frames")
CLIP_METADATA += ("frames", "wire_versions", "performers")
"""The keys of ``lucy takes --json`` a clip's ``metadata["lucy_live"]`` holds, besides
``"take"`` (the take file's absolute path)."""


class TimelineError(ValueError):
    """Takes that cannot make one timeline; the message names each take and why."""


def _opentimelineio():
    try:
        import opentimelineio
    except ImportError:
        raise TimelineError(
            "the opentimelineio package is not installed in this Python: `make setup` "
            f"installs it (or pip install opentimelineio=={OTIO_VERSION})"
        ) from None
    return opentimelineio


def check_takes(takes: list[TakeInfo]) -> Rate:
    """The one timecode rate of ``takes``, or a :class:`TimelineError` naming every take
    without a timecode, or the takes of each rate when there are several."""
    if not takes:
        raise TimelineError("no takes to put on a timeline")
    untimed = [str(t.path) for t in takes if t.start is None]
    if untimed:
        raise TimelineError(
            f"{len(untimed)} take(s) have no timecode (recorded before wire v2), so they have "
            f"no place on a timeline: {', '.join(untimed)}; leave them out"
        )
    by_rate: dict[Rate, list[str]] = {}
    for take in takes:
        by_rate.setdefault(take.rate, []).append(str(take.path))
    if len(by_rate) > 1:
        listed = "; ".join(f"at {rate}: {', '.join(paths)}" for rate, paths in by_rate.items())
        raise TimelineError(
            f"takes at {len(by_rate)} timecode rates ({listed}): an edit timeline runs at one "
            "rate; write one timeline for each rate's takes"
        )
    return takes[0].rate


def _clip(otio, take: TakeInfo, fps: float):
    """The take as a clip from its first timecode frame, for its timecode frames."""
    span = otio.opentime.TimeRange(
        otio.opentime.RationalTime(take.start.frame, fps),
        otio.opentime.RationalTime(take.timecode_frames, fps),
    )
    reference = otio.schema.ExternalReference(
        target_url=Path(take.path).resolve().as_uri(), available_range=span
    )
    listed = take.to_json()
    metadata = {key: listed[key] for key in CLIP_METADATA}
    metadata["take"] = str(Path(take.path).resolve())
    return otio.schema.Clip(
        name=Path(take.path).stem,
        media_reference=reference,
        source_range=span,
        metadata={"lucy_live": metadata},
    )


def _lanes(takes: list[TakeInfo]) -> list[list[TakeInfo]]:
    """The takes in timecode order (then by file), each on the first lane whose last take
    ends before it starts (frames since midnight at one rate)."""
    lanes: list[list[TakeInfo]] = []
    ends: list[int] = []
    for take in sorted(takes, key=lambda t: (t.start.frame, str(t.path))):
        for index, end in enumerate(ends):
            if end <= take.start.frame:
                lanes[index].append(take)
                ends[index] = take.start.frame + take.timecode_frames
                break
        else:
            lanes.append([take])
            ends.append(take.start.frame + take.timecode_frames)
    return lanes


def build_timeline(takes: list[TakeInfo], name: str = "Lucy Live takes"):
    """The ``opentimelineio.schema.Timeline`` of ``takes`` (see the module docstring);
    :class:`TimelineError` when they cannot make one (:func:`check_takes`)."""
    otio = _opentimelineio()
    rate = check_takes(takes)
    fps = float(rate.fps)
    lanes = _lanes(takes)
    origin = min(t.start.frame for t in takes)
    timeline = otio.schema.Timeline(
        name=name,
        global_start_time=otio.opentime.RationalTime(origin, fps),
        metadata={
            "lucy_live": {"timecode_rate": str(rate), "drop_frame": rate.drop_frame},
        },
    )
    for index, lane in enumerate(lanes):
        track = otio.schema.Track(
            name="Takes" if index == 0 else f"Takes {index + 1}",
            kind=otio.schema.TrackKind.Video,
        )
        cursor = origin  # frames since midnight where the track's last item ends
        for take in lane:
            if take.start.frame > cursor:
                track.append(
                    otio.schema.Gap(
                        duration=otio.opentime.RationalTime(take.start.frame - cursor, fps)
                    )
                )
            track.append(_clip(otio, take, fps))
            cursor = take.start.frame + take.timecode_frames
        timeline.tracks.append(track)
    return timeline


def write_timeline(takes: list[TakeInfo], path: str | Path):
    """Write the timeline of ``takes`` to ``path`` (``FILE.otio``, OTIO's JSON) and return
    it; refused (nothing written) with a :class:`TimelineError`."""
    path = Path(path)
    if path.suffix != ".otio":
        raise TimelineError(f"--otio {path}: expected FILE.otio (OpenTimelineIO's JSON)")
    otio = _opentimelineio()
    timeline = build_timeline(takes, name=path.stem)
    otio.adapters.write_to_file(timeline, str(path))
    return timeline
