"""The guided calibration on the live stream (the Lucy > Live > Calibrate panel).

The core's :class:`~..core.calibration.CalibrationSession` finds each step's hold and
makes the profile; the wizard here adds a countdown before each step (seconds, for the
performer to get into the pose), feeds it every new body frame once, as it arrived, and
keeps the message the panel shows. No bpy: it reads the receiver only.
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
    last_sequence: int | None = None  # the last frame fed

    @classmethod
    def begin(
        cls, height_guess_m: float = 1.70, countdown_s: float = 3.0, hold_s: float = 1.0
    ) -> CalibrationWizard:
        """A wizard at its first step, counting down from ``countdown_s``; each step is
        captured when the performer holds still for ``hold_s`` seconds."""
        wizard = cls(CalibrationSession(height_guess=height_guess_m, hold_s=hold_s), countdown_s)
        wizard.countdown_until = time.monotonic() + countdown_s
        return wizard

    def countdown_left(self) -> float:
        return max(0.0, self.countdown_until - time.monotonic())

    def redo(self, name: str | None = None) -> None:
        """Perform ``name`` (default: the last captured step) again, and those after it."""
        self.session.redo(name)
        self.countdown_until = time.monotonic() + self.countdown_s

    def feed_newest(self, receiver: LiveReceiver, performer: int = 0) -> PerformerProfile | None:
        """Feed ``performer``'s newest body frame (after the countdown, each frame once) and return
        the calibrated profile when that frame captured the last step (None before, and
        when the profile cannot be made: :attr:`message` names the step to redo)."""
        if self.countdown_left() > 0.0:
            return None
        # Every new frame once, as it arrived (not the tick's interpolation, which repeats
        # a frame when the tick outruns the stream): holds are timed on capture times.
        frame = receiver.newest_of(performer)
        if frame is None or frame.sequence == self.last_sequence:
            return None
        self.last_sequence = frame.sequence
        sample = interpolate_frames(frame, frame, 0.0, frame.capture_time_ns)
        samples = sample.to_sensor_samples()
        if not sample.strain_valid:  # no gauges (their zeros are no reading)
            samples = replace(samples, strain=np.zeros((1, 0)))
        status = self.session.feed(samples)
        self.status = status
        if status.rejected:
            self.message = f"that pose is not {status.step.name}: {status.step.instruction}"
        if status.captured:
            self.countdown_until = time.monotonic() + self.countdown_s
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
