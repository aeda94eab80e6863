"""The guided calibration on the live stream (the Lucy > Live > Calibrate panel).

The core's :class:`~..core.calibration.CalibrationSession` finds each step's hold and
makes the profile; the wizard here adds a countdown before each step (seconds, for the
performer to get into the pose), feeds it every body frame captured after the last one
fed (after the countdown's end, at the start of a step), each once and however slow the
tick, and keeps the message the panel shows. No bpy: it reads the receiver only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..core.calibration import CalibrationSession, SessionStatus
from ..core.profile import PerformerProfile
from ..live import LiveReceiver, interpolate_frames


@dataclass
class CalibrationWizard:
    """The guided calibration: the core's session (steps, hold detection, the profile), a
    countdown before each step, and the last status and message for the panel."""

    session: CalibrationSession
    countdown_s: float = 3.0
    countdown_until: float = 0.0  # time.monotonic() seconds
    status: SessionStatus | None = None
    message: str = ""
    # The capture time (ns, bridge clock) of the last frame fed, None before the first.
    last_capture_ns: int | None = None
    # A countdown was started: when it ends, feeding resumes with the frames captured
    # after its end (those of the countdown, the performer getting into the pose, are
    # never fed), however late the first tick after it comes.
    resume_after_countdown: bool = True

    @classmethod
    def begin(
        cls, height_guess_m: float = 1.70, countdown_s: float = 3.0, hold_s: float = 1.0
    ) -> CalibrationWizard:
        """A wizard at its first step, counting down from ``countdown_s``; each step is
        captured when the performer holds still for ``hold_s`` seconds."""
        wizard = cls(CalibrationSession(height_guess=height_guess_m, hold_s=hold_s), countdown_s)
        wizard.count_down()
        return wizard

    def count_down(self) -> None:
        """Count down ``countdown_s`` again before the next step is captured (the frames
        of the countdown, the performer getting into the pose, are never fed)."""
        self.countdown_until = time.monotonic() + self.countdown_s
        self.resume_after_countdown = self.resume_after_countdown or self.countdown_s > 0.0

    def countdown_left(self) -> float:
        return max(0.0, self.countdown_until - time.monotonic())

    def redo(self, name: str | None = None) -> None:
        """Perform ``name`` (default: the last captured step) again, and those after it."""
        self.session.redo(name)
        self.count_down()

    def feed_new_frames(
        self, receiver: LiveReceiver, performer: int = 0
    ) -> PerformerProfile | None:
        """Feed ``performer``'s body frames captured after the last one fed (after the
        countdown's end, when a step starts), each once and oldest first, and return the
        calibrated profile when one of them captured the last step (None before, and when
        the profile cannot be made: :attr:`message` names the step to redo).

        Every frame, not the newest of each call: a hold is timed on capture times, and a
        tick slowed by a loaded machine (a render, a busy CPU) would otherwise judge it on
        a frame or two a second and miss a pose held for the whole hold. A capture ends
        the call; the frames after it wait for the next step (and its countdown)."""
        if self.countdown_left() > 0.0:
            return None
        newest = receiver.newest_of(performer)
        if newest is None:
            return None
        if self.resume_after_countdown:
            self.resume_after_countdown = False
            # The countdown's end on the bridge's capture clock (the receiver's clock
            # mapping); never past the newest frame, which is always fed.
            ended_ns = receiver.capture_time_for(0.0, round(self.countdown_until * 1e9))
            self.last_capture_ns = min(ended_ns, newest.capture_time_ns - 1)
        # The frames as they arrived (not the tick's interpolation, which repeats a frame
        # when the tick outruns the stream); a late frame older than the last fed is left.
        status = None
        for frame in receiver.frames_of_after(performer, self.last_capture_ns):
            self.last_capture_ns = frame.capture_time_ns
            sample = interpolate_frames(frame, frame, 0.0, frame.capture_time_ns)
            samples = sample.to_sensor_samples()
            if not sample.strain_valid:  # no gauges (their zeros are no reading)
                samples = replace(samples, strain=np.zeros((1, 0)))
            status = self.session.feed(samples)
            if status.rejected:
                self.message = f"that pose is not {status.step.name}: {status.step.instruction}"
            if status.captured:
                break
        if status is None:
            return None
        self.status = status
        if status.captured:
            self.count_down()
            self.message = f"captured {status.captured_step}"
        if not (self.session.done and status.captured):  # the last step: once, not every tick
            return None
        try:
            profile = self.session.profile(name="calibrated performer")
        except ValueError as error:  # CalibrationError names the step to redo
            self.message = f"{error}: redo that step"
            return None
        self.message = f"calibrated: {profile.height:.2f} m"
        return profile
