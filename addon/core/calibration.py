"""Calibrating a performer from the sensors: the steps, the hold detector, the profile.

Pure numpy; the live wizard (Blender) and ``lucy calibrate`` (a take file) both drive it.
Frames and units are those of :class:`body.SensorSamples`: metres, studio frame with
Blender axes (Z up, the performer facing -Y, their left +X), quaternions (w, x, y, z)
sensor frame to studio frame, strain raw [0, 1], seconds.

The sequence (:data:`STEPS`, in order), each a :class:`CalibrationStep` with a ``name``
and a one-line ``instruction`` for the performer: ``reference`` (sensor orientations),
``arms_hanging`` (fists and mouth open: strain closed), ``arms_spread`` (hands open,
mouth shut: strain open; with the hanging arms it gives shoulders and arm length),
``hands_on_shoulders``, ``hands_to_face``, ``hands_together``,
``hands_on_opposite_shoulders``, ``hands_on_hips``, ``hands_on_knees``, ``hands_on_head``
(touches: landmarks where the palms were; the head's top gives the stature),
``feet_together``, ``one_step`` (kept for the tables: poses in the profile).

Live use (one frame at a time)::

    session = CalibrationSession(height_guess=1.75, hold_s=1.0, mounting=None)
    status = session.feed(frame)     # frame: SensorSamples of one (or a few) samples
    status.step                      # the CalibrationStep to perform (None when done)
    status.index, status.count       # its place in the sequence (0-based), of 12
    status.progress                  # 0..1 of the hold; status.still, status.moved
    status.captured                  # True on the feed a step's hold completed
    status.captured_step             # ... and which step that was
    status.rejected                  # a hold that does not look like the step (not taken)
    session.held                     # step name -> HeldPose (frames; .mean())
    session.redo("hands_on_hips")    # perform that step again (and those after it)
    session.redo()                   # the last captured step again
    profile = session.profile()      # once session.done (PerformerProfile)

The position thresholds scale with the height: the guess until the reference pose is
captured, then the neck-base height / 0.818. As offline, a step is the first hold that
looks like it (the reference: the first hold); a hold that does not is not captured
(``status.rejected``). After each capture the performer must move before the next hold
counts, except for a step with ``same_pose_as_previous`` (the hanging arms after the
reference) when no strain gauge reads: without gauges the two poses are the same (only
the fists and open mouth tell them apart), so a second hold, even the reference held on,
is captured; with gauges the gauges must move first (the fists).

:class:`HoldDetector` alone says when the performer has held still long enough: every
valid sensor within ``still_fraction`` x height of its mean over the hold, orientations
within ``still_deg``, strain within ``still_strain``; for the next hold to count the
performer must first move (a sensor ``moved_fraction`` x height away from the last
captured pose, or the strain by ``moved_strain``).

Offline, :func:`find_held_poses` (samples, hold_s=0.5, mounting=None) ->
``[(step name, SensorSamples)]`` finds the held poses of a whole calibration take in
order (each step's hold is the first later hold that looks like it;
:class:`CalibrationError` names the step not found), and
:func:`calibrate_take` (samples, hold_s, mounting, name, source) does both.
:func:`calibrate` (held: step name -> SensorSamples or HeldPose; mounting (7, 3) m) ->
:class:`PerformerProfile` computes:

- sensor orientation offsets from the reference pose (every segment's orientation is
  the identity there); sensor *position* offsets are mounting data (where each sensor
  sits on its segment, metres, segment frame): given (``mounting``, e.g. the previous
  profile's), zero by default (the sensor on its attention point);
- waist and neck-base heights, the head offset, hip joints and leg length (ankles under
  the hips) from the reference pose; shoulder joints and arm length from the straight
  hanging and spread arms (the wrist's circle about the shoulder); upper/lower splits,
  foot length and palm offsets by Winter's ratios;
- stature from the palms on the head; landmarks in their segment frames from the touches
  (both palms averaged where both touch); the rest (chin, chest, soles) by the anatomical
  rule shared with the bridge (:func:`body.anatomical_landmarks`);
- strain open/closed per channel from the spread and hanging steps where the gauge moved
  (``MIN_STRAIN_RANGE``), else 0 and 1;
- ``extra["calibration"]``: each step's averaged sensor pose (for the tables' rows).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from ...common import rotation_arrays as quat
from ...common.body import (
    BODY_POINTS,
    FOOT_L,
    FOOT_R,
    HAND_L,
    HAND_R,
    HEAD,
    NECK,
    PERFORMER_HEIGHT_RANGE_M,
    POINT_COUNT,
    STRAIN_CHANNEL_COUNT,
    STRAIN_CHANNELS,
    WAIST,
    SensorSamples,
    anatomical_landmarks,
)
from .ik import two_bone_ik
from .profile import PerformerProfile, ProfileError

SIDES: Final = ("L", "R")
_DOWN = np.array([0.0, 0.0, -1.0])
_FORWARD = np.array([0.0, -1.0, 0.0])
_UP = np.array([0.0, 0.0, 1.0])

# Winter's segment ratios (of stature) for what the sensors cannot separate.
UPPER_ARM_SHARE: Final = 0.186 / (0.186 + 0.146)
THIGH_SHARE: Final = 0.245 / (0.245 + 0.246)
FOOT_LENGTH_RATIO: Final = 0.152
HAND_RATIO: Final = 0.108
NECK_BASE_RATIO: Final = 0.818  # neck base height / stature, for the first size guess
OFFLINE_HOLD_S: Final = 0.5  # a take's holds: still this long (the live wizard asks 1 s)
MIN_STRAIN_RANGE: Final = 0.05


class CalibrationError(ValueError):
    """A calibration that cannot be completed; the message names the step."""


@dataclass(frozen=True)
class CalibrationStep:
    """One pose of the sequence: ``name``, the ``instruction`` shown to the performer,
    ``touches`` ((side, landmark) pairs: that palm is on that landmark), and
    ``same_pose_as_previous`` (the body may stay as in the previous step: when no strain
    gauge reads, a live session then captures it after a second hold without asking the
    performer to move first)."""

    name: str
    instruction: str
    touches: tuple[tuple[str, str], ...] = ()
    same_pose_as_previous: bool = False


STEPS: Final = (
    CalibrationStep(
        "reference",
        "Stand straight facing the camera, feet under the hips, arms hanging straight "
        "down, palms on the thighs",
    ),
    CalibrationStep(
        "arms_hanging",
        "Arms still hanging straight down: make fists and open the mouth wide",
        same_pose_as_previous=True,
    ),
    CalibrationStep(
        "arms_spread",
        "Spread the arms straight out to the sides at shoulder height, hands open, mouth shut",
    ),
    CalibrationStep(
        "hands_on_shoulders",
        "Put each hand on top of its own shoulder",
        (("L", "LM-shoulder.L"), ("R", "LM-shoulder.R")),
    ),
    CalibrationStep(
        "hands_to_face",
        "Put both palms on the face",
        (("L", "LM-face"), ("R", "LM-face")),
    ),
    CalibrationStep("hands_together", "Press the palms together in front of the chest"),
    CalibrationStep(
        "hands_on_opposite_shoulders",
        "Cross the arms: each hand on top of the other shoulder",
        (("L", "LM-shoulder.R"), ("R", "LM-shoulder.L")),
    ),
    CalibrationStep(
        "hands_on_hips",
        "Put the hands on the hips",
        (("L", "LM-hip.L"), ("R", "LM-hip.R")),
    ),
    CalibrationStep(
        "hands_on_knees",
        "Bend forward and put the hands on the knees",
        (("L", "LM-knee.L"), ("R", "LM-knee.R")),
    ),
    CalibrationStep(
        "hands_on_head",
        "Put both palms flat on top of the head",
        (("L", "LM-head_top"), ("R", "LM-head_top")),
    ),
    CalibrationStep("feet_together", "Arms hanging, stand with the feet together"),
    CalibrationStep("one_step", "Take one step forward with the left foot and stay there"),
)
STEP_NAMES: Final = tuple(step.name for step in STEPS)

_SEGMENT_POINT: Final = {"pelvis": WAIST, "chest": NECK, "head": HEAD}


def step(name: str) -> CalibrationStep:
    """The step called ``name``."""
    for s in STEPS:
        if s.name == name:
            return s
    raise CalibrationError(f"unknown calibration step {name!r}: expected one of {STEP_NAMES}")


# --------------------------------------------------------------------------------------
# Held poses


@dataclass(frozen=True)
class HeldPose:
    """The frames a step was held for, and their average (one sample)."""

    step: str
    frames: SensorSamples

    def mean(self) -> SensorSamples:
        return average_samples(self.frames)


def average_samples(frames: SensorSamples) -> SensorSamples:
    """One sample: the mean of ``frames``' valid readings (quaternions averaged on one
    hemisphere); a sensor never valid stays invalid."""
    valid = frames.valid & np.all(np.isfinite(frames.positions), axis=-1)
    valid &= np.all(np.isfinite(frames.orientations), axis=-1)
    positions = np.full((1, POINT_COUNT, 3), np.nan)
    orientations = np.full((1, POINT_COUNT, 4), np.nan)
    ok = valid.any(axis=0)
    for i in np.flatnonzero(ok):
        positions[0, i] = frames.positions[valid[:, i], i].mean(axis=0)
        q = frames.orientations[valid[:, i], i]
        q = np.where(np.sum(q * q[0], axis=-1, keepdims=True) < 0, -q, q)
        orientations[0, i] = quat.normalise(q.mean(axis=0))
    strain = np.nanmean(frames.strain, axis=0)[None] if len(frames.strain) else frames.strain
    times = np.array([float(np.mean(frames.times_s))])
    return SensorSamples(times, positions, orientations, ok[None], strain)


def _frames(samples: SensorSamples, index) -> SensorSamples:
    return SensorSamples(
        samples.times_s[index],
        samples.positions[index],
        samples.orientations[index],
        samples.valid[index],
        samples.strain[index],
    )


@dataclass(frozen=True)
class HoldStatus:
    """What :meth:`HoldDetector.feed` saw: ``still`` (within the thresholds since
    ``still_since_s``), ``progress`` 0..1 of the hold, ``moved`` (away from the last
    capture, so a hold may count), ``held`` (the hold just completed; ``frames`` its
    samples)."""

    still: bool
    progress: float
    moved: bool
    held: bool = False
    frames: SensorSamples | None = None
    still_since_s: float = 0.0


@dataclass
class HoldDetector:
    """Says when the performer has held a pose long enough (see the module docstring).

    ``height`` (m) scales the position thresholds; ``hold_s`` seconds to hold."""

    height: float = 1.70
    hold_s: float = 1.0
    still_fraction: float = 0.012
    still_deg: float = 4.0
    still_strain: float = 0.04
    moved_fraction: float = 0.06
    moved_strain: float = 0.25
    _run: list = field(default_factory=list, repr=False)
    _last: SensorSamples | None = field(default=None, repr=False)
    _moved: bool = field(default=True, repr=False)
    _sums: list = field(default_factory=list, repr=False)

    def reset(self, last: SensorSamples | None = None) -> None:
        """Forget the current hold; ``last``: a pose the performer must move away from
        before the next hold counts (None: any hold counts)."""
        self._run = []
        self._last = last
        self._moved = last is None

    def _differs(self, a: SensorSamples, b: SensorSamples, tol: float, tol_strain: float):
        both = a.valid[0] & b.valid[0]
        gap = np.linalg.norm(a.positions[0] - b.positions[0], axis=-1)
        if np.any(both & (gap > tol * self.height)):
            return True
        if a.strain.shape == b.strain.shape and a.strain.size:
            return bool(np.any(np.abs(a.strain[0] - b.strain[0]) > tol_strain))
        return False

    def feed(self, samples) -> HoldStatus:
        """Take the next sample(s) (a :class:`SensorSamples`, oldest first); the status
        after the last one."""
        samples = SensorSamples.coerce(samples)
        status = HoldStatus(False, 0.0, self._moved)
        for i in range(len(samples)):
            status = self._feed_one(_frames(samples, slice(i, i + 1)))
        return status

    def _run_mean(self) -> SensorSamples:
        """The current run's mean as one sample, from running sums (O(1) a frame)."""
        count, pos, quats, valid, strain, first_q = self._sums
        n = np.maximum(valid, 1)[:, None]
        q = quats / np.maximum(np.linalg.norm(quats, axis=-1, keepdims=True), 1e-12)
        q = np.where(valid[:, None] > 0, q, first_q)
        return SensorSamples(
            np.zeros(1), (pos / n)[None], q[None], (valid > 0)[None], (strain / count)[None]
        )

    def _add(self, frame: SensorSamples) -> None:
        ok = frame.valid[0] & np.all(np.isfinite(frame.positions[0]), axis=-1)
        ok &= np.all(np.isfinite(frame.orientations[0]), axis=-1)
        pos = np.where(ok[:, None], frame.positions[0], 0.0)
        q = np.where(ok[:, None], frame.orientations[0], 0.0)
        strain = np.nan_to_num(frame.strain[0])
        if not self._run:
            first_q = np.where(ok[:, None], q, quat.IDENTITY)
            self._sums = [1, pos, q, ok.astype(int), strain, first_q]
            return
        count, s_pos, s_q, s_valid, s_strain, first_q = self._sums
        # Quaternions summed on the hemisphere of the run's first reading.
        unset = (s_valid == 0) & ok
        first_q = np.where(unset[:, None], q, first_q)
        q = np.where(np.sum(q * first_q, axis=-1, keepdims=True) < 0, -q, q)
        self._sums = [count + 1, s_pos + pos, s_q + q, s_valid + ok, s_strain + strain, first_q]

    def _feed_one(self, frame: SensorSamples) -> HoldStatus:
        if not self._moved and self._last is not None:
            self._moved = self._differs(frame, self._last, self.moved_fraction, self.moved_strain)
        if self._run:
            mean = self._run_mean()
            # A glove that stops or starts reading changes what a frame holds (no strain
            # channels, or some): the hold starts again rather than mixing the two.
            if (
                frame.strain.shape != mean.strain.shape
                or self._differs(frame, mean, self.still_fraction, self.still_strain)
                or self._turned(frame, mean)
            ):
                self._run = []
        self._add(frame)
        self._run.append(frame)
        start = float(self._run[0].times_s[0])
        now = float(frame.times_s[0])
        progress = min(1.0, (now - start) / self.hold_s) if self.hold_s > 0 else 1.0
        held = progress >= 1.0 and self._moved
        if held:
            frames = _concat(self._run)
            self.reset(average_samples(frames))
            return HoldStatus(True, 1.0, True, True, frames, start)
        return HoldStatus(len(self._run) > 1, progress, self._moved, still_since_s=start)

    @property
    def moved(self) -> bool:
        """Whether the performer has moved away from the last captured pose."""
        return self._moved

    def still_at(self, frame: SensorSamples, pose: SensorSamples) -> bool:
        """Whether one-sample ``frame`` is within the stillness thresholds of ``pose``."""
        if self._differs(frame, pose, self.still_fraction, self.still_strain):
            return False
        return not self._turned(frame, pose)

    def _turned(self, a: SensorSamples, b: SensorSamples) -> bool:
        both = a.valid[0] & b.valid[0]
        dot = np.abs(np.sum(a.orientations[0] * b.orientations[0], axis=-1))
        angle = 2.0 * np.degrees(np.arccos(np.clip(dot, -1.0, 1.0)))
        return bool(np.any(both & (angle > self.still_deg)))


def _concat(frames: Sequence[SensorSamples]) -> SensorSamples:
    return SensorSamples(
        np.concatenate([f.times_s for f in frames]),
        np.concatenate([f.positions for f in frames]),
        np.concatenate([f.orientations for f in frames]),
        np.concatenate([f.valid for f in frames]),
        np.concatenate([f.strain for f in frames]),
    )


@dataclass(frozen=True)
class SessionStatus:
    """The wizard's view: the ``step`` to perform (None when done), its ``index`` of
    ``count``, the hold's ``progress`` 0..1, whether the performer is ``still`` and has
    ``moved`` since the last capture, and ``captured`` (a step completed on this feed;
    ``captured_step`` names it). ``rejected``: a hold completed on this feed that does not
    look like the step (not captured: the performer is not in its pose yet)."""

    step: CalibrationStep | None
    index: int
    count: int
    progress: float
    still: bool
    moved: bool
    captured: bool = False
    captured_step: str | None = None
    rejected: bool = False


class CalibrationSession:
    """The steps performed live, in order, with a hold detector (see the module docstring).

    ``height_guess`` (m) sets the thresholds until the reference pose gives a better one;
    ``hold_s`` seconds each pose is held; ``mounting`` (7, 3) sensor position offsets."""

    def __init__(
        self,
        height_guess: float = 1.70,
        hold_s: float = 1.0,
        mounting: np.ndarray | None = None,
        steps: Sequence[CalibrationStep] = STEPS,
    ) -> None:
        self.steps = tuple(steps)
        self.mounting = mounting
        self.detector = HoldDetector(height=height_guess, hold_s=hold_s)
        self.held: dict[str, HeldPose] = {}
        self.index = 0
        self._leave: SensorSamples | None = None  # the current step needs a move from it

    @property
    def done(self) -> bool:
        return self.index >= len(self.steps)

    @property
    def current(self) -> CalibrationStep | None:
        return None if self.done else self.steps[self.index]

    def feed(self, samples) -> SessionStatus:
        """Take the next sample(s); capture the current step when its hold completes."""
        if self.done:
            return self._status(HoldStatus(False, 1.0, False))
        samples = SensorSamples.coerce(samples)
        status = HoldStatus(False, 0.0, self.detector.moved)
        for i in range(len(samples)):
            status = self.detector.feed(_frames(samples, slice(i, i + 1)))
            if not status.held:
                continue
            current = self.steps[self.index]
            held = HeldPose(current.name, status.frames)
            mean = held.mean()
            if self.index > 0 and not self._looks_like(current.name, mean):
                # As offline: a step is the first hold that looks like it.
                self.detector.reset(self._leave)
                return self._status(status, rejected=True)
            self.held[current.name] = held
            if current.name == "reference":
                self.detector.height = _height_guess(mean)
            self.index += 1
            following = None if self.done else self.steps[self.index]
            self._leave = None if _may_share_hold(following, status.frames) else mean
            self.detector.reset(self._leave)
            return self._status(status, captured=current.name)
        return self._status(status)

    def _looks_like(self, name: str, mean: SensorSamples) -> bool:
        reference = self.held.get("reference")
        if reference is None:
            return True
        mounting = np.zeros((POINT_COUNT, 3)) if self.mounting is None else self.mounting
        mounting = np.asarray(mounting, float)
        ref = reference.mean()
        mounts = ref.orientations[0]
        view = _PoseView(mean, mounts, mounting)
        return _looks_like(name, view, self.detector.height, _PoseView(ref, mounts, mounting))

    def redo(self, name: str | None = None) -> None:
        """Perform ``name`` (default: the last captured step) again, and those after it."""
        names = [s.name for s in self.steps]
        if name is None:
            name = names[max(self.index - 1, 0)]
        if name not in names:
            raise CalibrationError(f"redo: unknown step {name!r}: expected one of {names}")
        self.index = names.index(name)
        for later in names[self.index :]:
            self.held.pop(later, None)
        self._leave = None
        self.detector.reset(None)

    def profile(self, name: str = "calibrated performer") -> PerformerProfile:
        """The performer profile from the captured steps (all of them)."""
        return calibrate(self.held, mounting=self.mounting, name=name)

    def _status(
        self, hold: HoldStatus, captured: str | None = None, rejected: bool = False
    ) -> SessionStatus:
        return SessionStatus(
            self.current,
            self.index,
            len(self.steps),
            0.0 if captured or rejected else hold.progress,
            hold.still,
            hold.moved,
            captured is not None,
            captured,
            rejected,
        )


def has_strain(frames: SensorSamples) -> bool:
    """Whether ``frames`` carry strain-gauge readings (any finite channel)."""
    return bool(frames.strain.size) and bool(np.isfinite(frames.strain).any())


def _may_share_hold(following: CalibrationStep | None, frames: SensorSamples) -> bool:
    """Whether step ``following`` may be captured live from the hold just captured
    (``frames``) without the performer moving first. Only a ``same_pose_as_previous``
    step (the hanging arms after the reference), and only when no strain gauge reads:
    the gauges (fists, open mouth) are all that tells those two poses apart, so with
    gauges the performer must move them first (else the reference held a little longer
    is taken for the fists, and the gauges' ranges are lost); without gauges the two
    poses are one and the same, and the reference's hold, held on, serves both."""
    if following is None or not following.same_pose_as_previous:
        return False
    return not has_strain(frames)


def _height_guess(reference: SensorSamples) -> float:
    z = reference.positions[0, NECK, 2]
    if not np.isfinite(z) or z <= 0:
        return 1.70
    return float(np.clip(z / NECK_BASE_RATIO, *PERFORMER_HEIGHT_RANGE_M))


# --------------------------------------------------------------------------------------
# Offline: a whole take


def hold_intervals(
    samples: SensorSamples, height: float, hold_s: float = 1.0, **thresholds
) -> list[tuple[int, int]]:
    """Every still run of at least ``hold_s`` in ``samples``: (first, end) frame indices
    (end exclusive), in order, each as long as the stillness lasts."""
    samples = SensorSamples.coerce(samples)
    detector = HoldDetector(height=height, hold_s=hold_s, **thresholds)
    runs: list[tuple[int, int]] = []
    count = len(samples)
    i = 0
    while i < count:
        detector.reset(None)
        status = None
        while i < count:
            status = detector.feed(_frames(samples, slice(i, i + 1)))
            if status.held:
                break
            i += 1
        if i >= count:
            break
        first = int(np.searchsorted(samples.times_s, status.still_since_s))
        # Extend the run while the frames stay within the thresholds of its mean.
        mean = average_samples(status.frames)
        end = i + 1
        while end < count and detector.still_at(_frames(samples, slice(end, end + 1)), mean):
            end += 1
        runs.append((first, end))
        i = end
    return runs


def _local(q: np.ndarray, origin: np.ndarray, points: np.ndarray) -> np.ndarray:
    return quat.rotate_inverse(q, points - origin)


class _PoseView:
    """A held pose's attention points and frames, read with the reference mounts."""

    def __init__(self, mean: SensorSamples, mounts: np.ndarray, mounting: np.ndarray) -> None:
        self.q = quat.multiply(mean.orientations[0], quat.conjugate(mounts))
        self.points = mean.positions[0] - quat.rotate(self.q, mounting)
        self.strain = mean.strain[0] if mean.strain.size else np.zeros(0)

    def in_chest(self, point: int) -> np.ndarray:
        return _local(self.q[NECK], self.points[NECK], self.points[point])

    def in_pelvis(self, point: int) -> np.ndarray:
        return _local(self.q[WAIST], self.points[WAIST], self.points[point])


_HANGING_ARMS: Final = frozenset(("reference", "arms_hanging", "feet_together", "one_step"))
_HAND_MOVED_FRACTION: Final = 0.04  # of the stature: a hand away from hanging
_HAND_MOVED_DEG: Final = 15.0


def _hands_moved(v: _PoseView, reference: _PoseView, h: float) -> bool:
    """Whether both hands are away from where they hung in the reference pose (relative
    to the chest: the hands on the hips are a few centimetres from hanging for a
    long-armed performer, but turned)."""
    for hand in (HAND_L, HAND_R):
        gap = np.linalg.norm(v.in_chest(hand) - reference.in_chest(hand))
        a = quat.multiply(quat.conjugate(v.q[NECK]), v.q[hand])
        b = quat.multiply(quat.conjugate(reference.q[NECK]), reference.q[hand])
        angle = 2.0 * np.degrees(np.arccos(min(1.0, abs(float(np.sum(a * b))))))
        if gap < _HAND_MOVED_FRACTION * h and angle < _HAND_MOVED_DEG:
            return False
    return True


def _looks_like(name: str, v: _PoseView, h: float, reference: _PoseView | None = None) -> bool:
    """Whether a held pose looks like step ``name`` (thresholds in statures ``h``); given
    the ``reference`` pose, a step whose arms do not hang needs both hands away from
    their hanging place (the hanging arms are near enough the hands on the hips)."""
    if reference is not None and name not in _HANGING_ARMS and not _hands_moved(v, reference, h):
        return False
    wl, wr = v.in_chest(HAND_L), v.in_chest(HAND_R)
    hanging = wl[2] < -0.22 * h and wr[2] < -0.22 * h and abs(wl[1]) < 0.12 * h
    hanging &= abs(wr[1]) < 0.12 * h
    fl, fr = v.in_pelvis(FOOT_L), v.in_pelvis(FOOT_R)
    if name in ("reference", "arms_hanging"):
        return bool(hanging and abs(fl[0] - fr[0]) > 0.075 * h and abs(fl[1] - fr[1]) < 0.06 * h)
    if name == "arms_spread":
        return bool(wl[0] > 0.3 * h and wr[0] < -0.3 * h and min(wl[2], wr[2]) > -0.2 * h)
    if name == "hands_on_shoulders":
        return bool(wl[0] > 0.02 * h and wr[0] < -0.02 * h and _near_chest(v, wl, wr, h))
    if name == "hands_on_opposite_shoulders":
        return bool(wl[0] < -0.02 * h and wr[0] > 0.02 * h and _near_chest(v, wl, wr, h))
    if name == "hands_to_face":  # in front of the face, near the midline
        near = max(abs(wl[0]), abs(wr[0])) < 0.08 * h
        in_front = max(wl[1], wr[1]) < 0
        return bool(near and in_front and 0.0 < wl[2] < 0.2 * h and 0.0 < wr[2] < 0.2 * h)
    if name == "hands_on_head":
        return bool(wl[2] > 0.12 * h and wr[2] > 0.12 * h)
    if name == "hands_together":
        gap = np.linalg.norm(wl - wr)
        above_waist = v.points[HAND_L, 2] > v.points[WAIST, 2]  # not down on the knees
        return bool(gap < 0.15 * h and wl[1] < -0.08 * h and wl[2] < 0.0 and above_waist)
    if name == "hands_on_hips":
        pl, pr = v.in_pelvis(HAND_L), v.in_pelvis(HAND_R)
        return bool(
            -0.06 * h < pl[2] < 0.2 * h
            and -0.06 * h < pr[2] < 0.2 * h
            and pl[0] > 0.06 * h
            and pr[0] < -0.06 * h
        )
    if name == "hands_on_knees":
        top = v.points[WAIST, 2] - 0.12 * h
        return bool(v.points[HAND_L, 2] < top and v.points[HAND_R, 2] < top and wl[1] < 0)
    if name == "feet_together":
        return bool(hanging and abs(fl[0] - fr[0]) < 0.075 * h)
    if name == "one_step":
        return bool(abs(fl[1] - fr[1]) > 0.08 * h)
    raise CalibrationError(f"unknown calibration step {name!r}")


def _near_chest(v: _PoseView, wl: np.ndarray, wr: np.ndarray, h: float) -> bool:
    above_waist = min(v.points[HAND_L, 2], v.points[HAND_R, 2]) > v.points[WAIST, 2]
    return bool(
        above_waist  # bent forward, the hands on the knees come near the chest
        and np.linalg.norm(wl) < 0.3 * h
        and np.linalg.norm(wr) < 0.3 * h
        and min(wl[2], wr[2]) > -0.15 * h
        and max(wl[2], wr[2]) < 0.1 * h
    )


def find_held_poses(
    samples,
    *,
    hold_s: float = OFFLINE_HOLD_S,
    mounting: np.ndarray | None = None,
    steps: Sequence[CalibrationStep] = STEPS,
) -> list[tuple[str, SensorSamples]]:
    """The held poses of a calibration take, in order: [(step name, frames)].

    The first hold is the reference pose; every later step takes the first later hold
    that looks like it (a hold long enough for two may serve two consecutive steps that
    look alike, e.g. the reference and the hanging arms). Raises
    :class:`CalibrationError` naming the first step not found."""
    samples = SensorSamples.coerce(samples)
    mounting = np.zeros((POINT_COUNT, 3)) if mounting is None else np.asarray(mounting, float)
    if len(samples) == 0:
        raise CalibrationError("calibration take is empty: no reference pose found")
    first = _frames(samples, slice(0, min(len(samples), 5)))
    height = _height_guess(average_samples(first))
    runs = hold_intervals(samples, height, hold_s)
    if not runs:
        raise CalibrationError(
            f"step 'reference' ({steps[0].instruction}) not found: the take has no pose "
            f"held still for {hold_s:g} s"
        )
    reference = average_samples(_frames(samples, slice(*runs[0])))
    height = _height_guess(reference)
    mounts = reference.orientations[0]
    views = [
        _PoseView(average_samples(_frames(samples, slice(a, b))), mounts, mounting) for a, b in runs
    ]
    out: list[tuple[str, SensorSamples]] = []
    k = 0  # the next run to look at
    split_from: int | None = None  # a run whose second half is still free
    for index, s in enumerate(steps):
        if index == 0:
            out.append((s.name, _frames(samples, slice(*runs[0]))))
            split_from, k = 0, 1
            continue
        found = next(
            (j for j in range(k, len(runs)) if _looks_like(s.name, views[j], height, views[0])),
            None,
        )
        if (
            found is None
            and split_from is not None
            and _looks_like(s.name, views[split_from], height, views[0])
        ):
            # No later hold: the previous one, held long enough for two, serves both.
            a, b = runs[split_from]
            span = samples.times_s[b - 1] - samples.times_s[a]
            if span >= 2.0 * hold_s:
                middle = int(np.searchsorted(samples.times_s, samples.times_s[a] + span / 2))
                out[-1] = (out[-1][0], _frames(samples, slice(a, middle)))
                out.append((s.name, _frames(samples, slice(middle, b))))
                split_from = None
                continue
        if found is None:
            after = f" after step {out[-1][0]!r}" if out else ""
            raise CalibrationError(
                f"step {s.name!r} ({s.instruction}) not found{after}: no later pose held "
                f"for {hold_s:g} s looks like it"
            )
        out.append((s.name, _frames(samples, slice(*runs[found]))))
        split_from, k = found, found + 1
    return out


def calibrate_take(
    samples,
    *,
    hold_s: float = OFFLINE_HOLD_S,
    mounting: np.ndarray | None = None,
    name: str = "calibrated performer",
    source: str = "",
) -> PerformerProfile:
    """:func:`find_held_poses` then :func:`calibrate`."""
    poses = find_held_poses(samples, hold_s=hold_s, mounting=mounting)
    return calibrate(dict(poses), mounting=mounting, name=name, source=source)


# --------------------------------------------------------------------------------------
# The profile


def calibrate(
    held,
    *,
    mounting: np.ndarray | None = None,
    name: str = "calibrated performer",
    source: str = "",
) -> PerformerProfile:
    """A :class:`PerformerProfile` from held poses (see the module docstring).

    ``held``: step name -> frames (:class:`SensorSamples`, averaged here) or
    :class:`HeldPose`, for every step of :data:`STEPS`; ``mounting`` (7, 3) metres,
    each sensor's position on its segment (segment frame), default zeros."""
    poses = _averaged_poses(held)
    mounting = _checked_mounting(mounting)
    _check_readings(poses)
    mounts = poses["reference"].orientations[0].copy()
    views = {key: _PoseView(p, mounts, mounting) for key, p in poses.items()}
    reference = views["reference"]
    body = _BodyMeasures(offsets={"head": reference.points[HEAD] - reference.points[NECK]})
    _measure_legs(reference, body)
    _measure_arms(views["arms_hanging"], views["arms_spread"], body)
    h, head_top = _stature(views["hands_on_head"], reference, _height_guess(poses["reference"]))
    palms = _palm_offsets(h)
    for side in SIDES:
        body.offsets[f"palm.{side}"] = palms[side]
    segments = _segments_and_feet(h, body)
    landmarks = anatomical_landmarks(
        h,
        head_top=head_top,
        shoulders={s: body.offsets[f"shoulder.{s}"] for s in SIDES},
        hips={s: body.offsets[f"hip.{s}"] for s in SIDES},
        palms=palms,
        thigh=segments["thigh"],
        ankle_height=segments["ankle_height"],
        foot_length=segments["foot_length"],
    )
    landmarks.update(_touched_landmarks(views, palms, landmarks, body.offsets, segments))
    strain_open, strain_closed, moved = _strain(views["arms_spread"], views["arms_hanging"])
    profile = PerformerProfile(
        name=name,
        height=h,
        segments={k: float(v) for k, v in segments.items()},
        offsets={k: np.asarray(v, dtype=float) for k, v in body.offsets.items()},
        waist_height=float(reference.points[WAIST][2]),
        neck_base_height=float(reference.points[NECK][2]),
        sensor_positions=mounting.copy(),
        sensor_orientations=mounts,
        landmarks=landmarks,
        strain_open=strain_open,
        strain_closed=strain_closed,
        strain_channels=STRAIN_CHANNELS,
        source=source,
        extra={"calibration": _calibration_record(poses, moved)},
    )
    # Round-trip through the validator, so a profile from here is always a valid one.
    try:
        return PerformerProfile.from_dict(profile.to_dict())
    except ProfileError as error:
        raise CalibrationError(f"calibration produced an invalid profile: {error}") from None


# The stages of :func:`calibrate`, in its order.


def _averaged_poses(held) -> dict[str, SensorSamples]:
    """Each held step's frames averaged into one sample; raises naming the first step of
    :data:`STEPS` that was not captured."""
    poses: dict[str, SensorSamples] = {}
    for key, value in dict(held).items():
        frames = value.frames if isinstance(value, HeldPose) else SensorSamples.coerce(value)
        poses[key] = average_samples(frames)
    missing = [s.name for s in STEPS if s.name not in poses]
    if missing:
        raise CalibrationError(
            f"calibration: step {missing[0]!r} ({step(missing[0]).instruction}) was not captured"
        )
    return poses


def _checked_mounting(mounting: np.ndarray | None) -> np.ndarray:
    """The sensors' positions on their segments, (7, 3) metres (zeros when not given)."""
    mounting = np.zeros((POINT_COUNT, 3)) if mounting is None else np.asarray(mounting, float)
    if mounting.shape != (POINT_COUNT, 3):
        raise CalibrationError(f"calibration mounting must be (7, 3) metres, got {mounting.shape}")
    return mounting


def _check_readings(poses: dict[str, SensorSamples]) -> None:
    """Every sensor read validly in every held pose (the reference's message first: its
    orientations become the mounts)."""
    reference = poses["reference"]
    for i, point in enumerate(BODY_POINTS):
        if not reference.valid[0, i]:
            raise CalibrationError(
                f"step 'reference': no valid reading of the {point} sensor while held"
            )
    for key, p in poses.items():
        bad = [BODY_POINTS[i] for i in range(POINT_COUNT) if not p.valid[0, i]]
        if bad:
            raise CalibrationError(f"step {key!r}: no valid reading of the {bad[0]} sensor")


@dataclass
class _BodyMeasures:
    """What :func:`calibrate`'s stages measure, filled in stage by stage: ``offsets``
    (joint and point offsets, metres, as :attr:`PerformerProfile.offsets`), ``leg`` and
    ``arm`` lengths (metres) and the mean ankle height over the floor (metres)."""

    offsets: dict[str, np.ndarray] = field(default_factory=dict)
    leg: float = 0.0
    arm: float = 0.0
    ankle: float = 0.0


def _measure_legs(reference: _PoseView, body: _BodyMeasures) -> None:
    """Hip joints and leg length: the ankles stand under the hip joints, which sit level
    with the waist point (reference pose)."""
    waist = reference.points[WAIST]
    ankle_heights = reference.points[[FOOT_L, FOOT_R], 2]
    body.leg = float(waist[2] - ankle_heights.mean())
    body.ankle = float(ankle_heights.mean())
    for side, foot in zip(SIDES, (FOOT_L, FOOT_R), strict=True):
        hip = reference.points[foot] - waist
        body.offsets[f"hip.{side}"] = np.array([hip[0], hip[1], 0.0])


def _measure_arms(hang: _PoseView, spread: _PoseView, body: _BodyMeasures) -> None:
    """Shoulder joints and arm length: the wrist hanging straight and spread straight
    lies on a circle about the shoulder: shoulder = hanging + L * up, |spread - shoulder|
    = L (chest frame)."""
    arms = []
    for side, hand in zip(SIDES, (HAND_L, HAND_R), strict=True):
        down, out = hang.in_chest(hand), spread.in_chest(hand)
        d = out - down
        if d[2] < 0.05:
            raise CalibrationError(
                f"step 'arms_spread': the {side} wrist is not raised above its hanging "
                f"position ({d[2]:.3f} m); {step('arms_spread').instruction}"
            )
        length = float(np.dot(d, d) / (2.0 * d[2]))
        arms.append(length)
        body.offsets[f"shoulder.{side}"] = down + length * _UP
    body.arm = float(np.mean(arms))


def _stature(head_view: _PoseView, reference: _PoseView, h: float) -> tuple[float, np.ndarray]:
    """(stature in metres, the head's top (3,) in the head's frame) from the palms on the
    head, starting from the guess ``h``: the palm offsets depend on the stature, and a few
    fixed-point steps converge to well under a millimetre. Raises outside
    :data:`PERFORMER_HEIGHT_RANGE_M`."""
    for _ in range(6):
        palms = _palm_offsets(h)
        top = []
        for side, hand in zip(SIDES, (HAND_L, HAND_R), strict=True):
            palm = head_view.points[hand] + quat.rotate(head_view.q[hand], palms[side])
            top.append(_local(head_view.q[HEAD], head_view.points[HEAD], palm))
        head_top = np.mean(top, axis=0)
        h = float(reference.points[HEAD, 2] + head_top[2])
    low, high = PERFORMER_HEIGHT_RANGE_M
    if not low <= h <= high:
        raise CalibrationError(
            f"step 'hands_on_head': the stature comes out {h:.2f} m, outside {low:g}-{high:g} m "
            "(sensor units or placement wrong?)"
        )
    return h, head_top


def _segments_and_feet(h: float, body: _BodyMeasures) -> dict[str, float]:
    """The profile's segment lengths (metres; upper/lower splits and the foot by Winter's
    ratios of the stature ``h``); adds the heel and toe offsets to ``body.offsets``."""
    foot_length = FOOT_LENGTH_RATIO * h
    for side in SIDES:
        body.offsets[f"heel.{side}"] = np.array([0.0, 0.25 * foot_length, -body.ankle])
        body.offsets[f"toe.{side}"] = np.array([0.0, -0.75 * foot_length, -body.ankle])
    return {
        "upper_arm": UPPER_ARM_SHARE * body.arm,
        "forearm": (1.0 - UPPER_ARM_SHARE) * body.arm,
        "thigh": THIGH_SHARE * body.leg,
        "shank": (1.0 - THIGH_SHARE) * body.leg,
        "ankle_height": body.ankle,
        "foot_length": foot_length,
    }


def _touched_landmarks(views, palms, landmarks, offsets, segments) -> dict:
    """Landmark -> (segment, (3,) metres in its frame) for every landmark a step's palm
    touched: where the palm was, in the touched segment's frame, averaged over the touches
    (the head's top is left as measured: it also gave the stature)."""
    touched: dict[str, list[np.ndarray]] = {}
    for s in STEPS:
        view = views[s.name]
        for side, landmark in s.touches:
            if landmark == "LM-head_top":
                continue
            hand = HAND_L if side == "L" else HAND_R
            palm = view.points[hand] + quat.rotate(view.q[hand], palms[side])
            segment = landmarks[landmark][0]
            origin, q = _segment_pose(view, segment, offsets, segments)
            touched.setdefault(landmark, []).append(_local(q, origin, palm))
    return {
        landmark: (landmarks[landmark][0], np.mean(values, axis=0))
        for landmark, values in touched.items()
    }


def _calibration_record(poses: dict[str, SensorSamples], moved: np.ndarray) -> dict:
    """``extra["calibration"]``: the steps, which strain gauges were calibrated, and each
    step's averaged sensor pose (positions metres, orientations (w, x, y, z), strain raw)."""
    return {
        "steps": list(STEP_NAMES),
        "strain_calibrated": [bool(m) for m in moved],
        "poses": {
            key: {
                "positions": _floats(p.positions[0]),
                "orientations": _floats(p.orientations[0]),
                "strain": _floats(p.strain[0]) if p.strain.size else [],
            }
            for key, p in poses.items()
        },
    }


def _floats(a) -> list:
    return np.asarray(a, dtype=float).tolist()


def _palm_offsets(h: float) -> dict[str, np.ndarray]:
    """Palm centre from the wrist (reference pose): a third of the hand down, on the
    palm side (Winter's hand length)."""
    return {
        side: np.array([-sign * 0.012 * h, 0.0, -0.33 * HAND_RATIO * h])
        for side, sign in (("L", 1.0), ("R", -1.0))
    }


def _segment_pose(view: _PoseView, segment: str, offsets, segments):
    """Origin (3,) and orientation (4,) of a performer segment in a held pose; thighs as
    the solver's performer legs build them (two-bone, bending towards the foot's front)."""
    if segment in _SEGMENT_POINT:
        i = _SEGMENT_POINT[segment]
        return view.points[i], view.q[i]
    if segment.startswith("thigh."):
        side = segment[-1]
        foot = FOOT_L if side == "L" else FOOT_R
        hip = view.points[WAIST] + quat.rotate(view.q[WAIST], offsets[f"hip.{side}"])
        forward = quat.rotate(view.q[foot], _FORWARD)
        sol = two_bone_ik(
            hip[None],
            view.points[foot][None],
            segments["thigh"],
            segments["shank"],
            forward[None],
            softness=0.0,
        )
        front = quat.unit(np.cross(sol.middle[0] - hip, sol.normal[0]))
        q = quat.frame_rotation(_DOWN, _FORWARD, quat.unit(sol.middle[0] - hip), front)
        return hip, q
    raise CalibrationError(f"calibration: no pose for segment {segment!r}")


def _strain(spread: _PoseView, hanging: _PoseView):
    count = STRAIN_CHANNEL_COUNT
    s_open, s_closed = np.zeros(count), np.ones(count)
    moved = np.zeros(count, bool)
    if spread.strain.shape == (count,) and hanging.strain.shape == (count,):
        moved = np.abs(hanging.strain - spread.strain) >= MIN_STRAIN_RANGE
        moved &= np.isfinite(hanging.strain) & np.isfinite(spread.strain)
        s_open = np.where(moved, spread.strain, 0.0)
        s_closed = np.where(moved, hanging.strain, 1.0)
    return s_open, s_closed, moved
