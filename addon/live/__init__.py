"""The receive half of the add-on's live session: frames from the bridge over UDP, counted,
kept, recorded and aligned in time. Pure Python and numpy: never imports bpy, mathutils or
bmesh, and its thread never touches Blender, so the Blender tick (a ``bpy.app.timers``
function on the main thread) only ever calls the non-blocking methods below.

Typical use by the tick::

    receiver = LiveReceiver(port=47474).start()        # register / "Connect"
    ...
    sample = receiver.sample_now(body_delay_s=0.040, camera_delay_s=0.060, lens_delay_s=0.080)
    if sample is not None:
        sensors = sample.to_sensor_samples()           # lucy_live.common.body.SensorSamples, N = 1
        camera = sample.camera                         # LiveCamera or None
        ...solve and write the pose...
        receiver.note_applied()
    stats = receiver.stats()                           # LinkStats, for the panel
    ...
    receiver.start_recording(path, header={"lens": ..., "performers": ...})
    receiver.stop_recording()                          # -> RecordingSummary
    receiver.stop()                                    # unregister / "Disconnect"

API (every name is exported here):

- :class:`LiveReceiver` ``(port=47474, *, address="127.0.0.1", multicast_group=None,
  interface="0.0.0.0", receive_buffer_bytes=4 MiB, ring_capacity=1024, horizon_s=2.0,
  sequence_window=4096, stale_after_s=0.25, lost_after_s=1.0, clock="same-machine")``.
  ``start()`` binds (``LiveReceiverError`` if it cannot) and starts a daemon thread;
  ``stop()`` joins it and closes the socket and any recording (idempotent; the port is
  free again at once); ``with LiveReceiver(...) as receiver:`` does both. Read-backs:
  ``port`` (the bound one, for port 0), ``receive_buffer_bytes`` (SO_RCVBUF granted),
  ``running``, ``recording``, ``sender`` (the host the stream's frames come from, None
  before the first: the bridge's status is accepted from it only).
- ``sample_at(capture_time_ns) -> LiveSample | None``: the frame at a bridge capture
  time, interpolated between the two ring frames around it (positions and strain linear,
  orientations slerp, camera angles along the shorter arc, position, zoom and focus
  linear); never extrapolated (``clamped``). ``capture_time_for(delay_s, now_ns=None)``:
  local "now minus delay" on the capture clock. ``sample_now(body_delay_s,
  camera_delay_s=None, lens_delay_s=None)`` combines the two with separate delays for the
  body, the camera pose and the lens. ``newest()``: the newest :class:`wire.Frame`.
- :class:`LiveSample`: ``positions`` (7, 3) m, ``orientations`` (7, 4) (w, x, y, z),
  ``valid``, ``held`` (valid in one bracketing frame only: that value held), ``status``,
  ``strain`` (S,) [0, 1] and ``strain_valid``, ``camera``, ``before_sequence``,
  ``after_sequence``, ``fraction``, ``clamped``; from wire v2 frames ``studio_time_ns``
  (ns since the Unix epoch, linear between the frames; None unless both have one),
  ``timecode`` and ``performer`` (the nearer frame's; None and 0 from v1 frames);
  ``to_sensor_samples()``. ``newest()`` keeps every field of the decoded frame.
- :class:`LiveCamera`: ``pan``, ``tilt``, ``roll`` degrees (FreeD meaning), ``position``
  m, ``zoom`` and ``focus`` raw encoder counts (float, interpolated), ``status``,
  ``pose_time_ns``, ``lens_time_ns``; ``to_camera_state()`` gives a
  :class:`wire.CameraState`.
- ``stats() -> LinkStats``: exact totals (received, in_order, late, repeated, too_old,
  lost, malformed, restarts), the same over the last second, frames and applied frames
  per second, transit (send -> arrival) and build (capture -> send) median and p95 in
  ms, the newest frame's age, per-point ``"ok"``/``"stale"``/``"lost"``, recording state.
  ``note_applied(count=1)`` counts what the tick applied.
- ``start_recording(path, header=None)`` / ``stop_recording() -> RecordingSummary``:
  every in-order and late frame, raw, appended on the receiver thread by the bridge's
  crash-safe :class:`lucy_live.common.take.TakeWriter`; loads with
  :func:`lucy_live.common.take.load` and ``addon.take_io.load_take``. The first write
  the disk refuses stops the recording (``recording_failure`` says why; the take keeps
  its whole frames; the frames after are counted in ``RecordingSummary.errors``, never
  buffered); ``record_event(event)`` appends a JSON event (a profile learnt later).

Clocks: capture and sent times on the wire are ``time.monotonic_ns()`` of the bridge's
machine (CLOCK_MONOTONIC on Linux); arrival times are ``time.monotonic_ns()`` here. With
the bridge on this machine they are one clock, which ``clock="same-machine"`` assumes;
``clock="follow"`` estimates the offset from the frames instead. Exceptions never leave
the thread: bad datagrams are counted as malformed (a frame outside the shared
plausibility limits of :mod:`lucy_live.common.plausibility`, and one whose sequence
number or times jump beyond plausibility, :attr:`Arrival.SUSPECT`, included), anything
else as internal errors (``LinkStats.internal_errors``, ``last_error``).
"""

from ...common.sequence import Arrival, SequenceCounter
from .bridge_status import BridgeStatusListener
from .receiver import (
    CLOCK_FOLLOW,
    CLOCK_SAME_MACHINE,
    DEFAULT_RECEIVE_BUFFER,
    LiveReceiver,
    LiveReceiverError,
    RecordingSummary,
)
from .sample import FrameRing, LiveCamera, LiveSample, interpolate_cameras, interpolate_frames
from .stats import POINT_LOST, POINT_OK, POINT_STALE, LinkStats

__all__ = [
    "CLOCK_FOLLOW",
    "CLOCK_SAME_MACHINE",
    "DEFAULT_RECEIVE_BUFFER",
    "POINT_LOST",
    "POINT_OK",
    "POINT_STALE",
    "Arrival",
    "BridgeStatusListener",
    "FrameRing",
    "LinkStats",
    "LiveCamera",
    "LiveReceiver",
    "LiveReceiverError",
    "LiveSample",
    "RecordingSummary",
    "SequenceCounter",
    "interpolate_cameras",
    "interpolate_frames",
]
