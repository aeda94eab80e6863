"""Recording a live session and handing the take to the bake.

A recording is a take written by the receiver's thread (crash-safe) with a header that
lets ``lucy bake`` reproduce the session (the performer profile, when known, and the
lens calibration), plus the capture time of every pose the session solved from it: the
bake keys those very poses, with the session's profile, tables, method, target and
delays, so the baked action plays back what was shown live. A session locked to the
studio clock also solves (without showing) the frames its timer missed, so that its
filters see every studio frame: those are keyed too, between the shown ones.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import bpy

from ...common.take import PROFILE_EVENT
from ..core.delays import LiveDelays
from ..core.lens import LensCalibration
from ..core.profile import PerformerProfile
from ..live import LiveReceiver
from .bake import BakeError, BakeOptions, BakeResult, bake_take
from .bake_check import BakeCheckError, bake_state, check_bake, take_back
from .report import print_report

MARGIN_NS = 20_000_000
"""Capture time (ns) a recording's first shown pose starts after the recording does: one
frame's bracket must already be in the take."""


class LiveRecording:
    """One take being recorded: its path, the first body capture time (ns) that belongs
    to it, the capture times (s) of the poses solved from it in order
    (``solved_times_s``, what the bake keys) and of those among them that were shown
    (``shown_times_s``)."""

    def __init__(self, path: str | Path, from_ns: int, profiled: set[int] | None = None) -> None:
        self.path = path
        self.from_ns = from_ns
        # Performer ids whose profile the take holds (its header's cast, or an event since).
        self.profiled: set[int] = set(profiled or ())
        self.shown_times_s: list[float] = []
        self.solved_times_s: list[float] = []
        self.started_monotonic = time.monotonic()

    def note_shown(self, body_time_ns: int, shown: bool = True) -> bool:
        """Note a pose solved (and ``shown``, or solved only to keep the filters' history)
        for the body capture time ``body_time_ns``, if it lies in the take. Returns
        whether it is the take's first pose: the take starts like a take there (the
        caller starts the solver's filters and planted feet afresh)."""
        if body_time_ns < self.from_ns:
            return False
        first = not self.solved_times_s
        self.solved_times_s.append(body_time_ns / 1e9)
        if shown:
            self.shown_times_s.append(body_time_ns / 1e9)
        return first

    def elapsed_s(self) -> float:
        return time.monotonic() - self.started_monotonic


def start_recording(
    receiver: LiveReceiver,
    path: str | Path,
    profile: PerformerProfile | None,
    lens: LensCalibration,
    delays: LiveDelays,
    frame_s: float,
    cast: list[dict] | None = None,
) -> LiveRecording:
    """Start the receiver recording the take ``path`` and return its :class:`LiveRecording`.
    Frames captured from now on are in the take; the first pose noted must find its
    bracketing frames in it: one frame's margin, plus how much earlier than the body the
    camera or the lens is taken (``delays`` at frames of ``frame_s`` seconds). ``cast``:
    the take header's cast (the bound performers, each with its profile), when known."""
    performers = {"live": profile.to_dict()} if profile is not None else {}
    header = {"performers": performers, "lens": lens.to_json()}
    if cast:
        header["cast"] = cast
    receiver.start_recording(path, header=header)
    profiled = {entry["id"] for entry in cast or () if entry.get("profile") is not None}
    newest = receiver.newest()
    if newest is None:
        # Recording from before the first datagram (``lucy live --record``): every frame
        # the session ever holds is in the take, whatever the bridge's clock.
        return LiveRecording(path, -(2**63), profiled)
    margin_ns = MARGIN_NS + int(delays.lead_before_body_s(frame_s) * 1e9)
    # Frames captured after the newest one held are in the take: on the bridge's own
    # capture clock, whichever machine the bridge runs on.
    return LiveRecording(path, newest.capture_time_ns + margin_ns, profiled)


def note_profile(
    receiver: LiveReceiver, recording: LiveRecording | None, performer: int, profile
) -> None:
    """A performer's profile learnt while recording (the bridge's, for a virtual
    performer) that the take's header lacks: appended as a ``"profile"`` event, which the
    take reader puts into the cast (``common.take.PROFILE_EVENT``), so ``lucy bake`` of
    the take needs no ``--profile``."""
    if recording is None or not receiver.recording or performer in recording.profiled:
        return
    recording.profiled.add(performer)
    receiver.record_event(
        {"event": PROFILE_EVENT, "performer": performer, "profile": profile.to_dict()}
    )


def bake_recording(
    receiver: LiveReceiver,
    recording: LiveRecording | None,
    rigs: list[tuple[str, BakeOptions]],
    scene: bpy.types.Scene,
    **callbacks,
) -> list[BakeResult]:
    """Stop the receiver's recording and bake its take onto each armature of ``rigs``
    (name, options: that character's performer, profile and tables, the session's method,
    target and delays), keyed at the capture times ``recording`` solved (every performer's
    frames of a bridge cycle share one capture time). The studio camera is keyed once,
    with the first. ``callbacks``: the bake's ``progress`` and ``report``, where given.
    Each bake is checked (:mod:`.bake_check`): one whose mapped bones do not move with
    the take is taken back off its rig and raises ``BakeCheckError`` (the take is kept)."""
    summary = receiver.stop_recording()
    times = list(recording.solved_times_s) if recording is not None else []
    if summary is None or len(times) < 2:
        raise BakeError("nothing recorded to bake: record for at least two live frames")
    missing = [name for name, _options in rigs if bpy.data.objects.get(name) is None]
    if missing:
        raise BakeError(f"no armature named {', '.join(map(repr, missing))} to bake onto")
    results = []
    for index, (name, options) in enumerate(rigs):
        keyed = replace(options, times_s=tuple(times), camera=options.camera and index == 0)
        arm = bpy.data.objects[name]
        before = bake_state(scene, arm)
        result = bake_take(summary.path, arm, scene, keyed, **callbacks)
        results.append(result)
        if result.action is not None:  # the rig's bones must move with the take
            verdict = check_bake(summary.path, arm, scene, keyed, result)
            callbacks.get("report", print_report)("INFO", verdict.describe())
            if not verdict.passed:
                take_back(scene, arm, result, before)
                raise BakeCheckError(f"{verdict.failure()} The take is kept: {summary.path}")
    return results
