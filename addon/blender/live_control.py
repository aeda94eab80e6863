"""The control channel on a live session: what the operator's session publishes, and how
a render node's session takes it on (:mod:`..program.control` is the channel itself).

:func:`state_of` reads a :class:`~.live_session.LiveSession` into a
:class:`~..program.control.ControlState`; :func:`apply_state` puts one onto another
session through its public setters and says what changed. The session's tick calls
:func:`apply_control` first and :func:`publish_control` last when ``session.control``
is set: a ``ControlListener``'s newest state is applied before the frame is solved, so a
node shows it from that very frame; a ``ControlPublisher`` publishes what the tick left
(at once when something changed, and every 0.5 s again).

``state_of`` runs on every operator tick, so it is cheap: the dict form of a profile,
tables or lens is made once per object (they are immutable: an edit makes a new one) and
kept, and equal states then compare by identity.
"""

from __future__ import annotations

import json
import weakref
from typing import TYPE_CHECKING

from ..core.lens import LensCalibration
from ..core.methods import DriveTarget, RetargetMethod
from ..program.control import ControlError, ControlListener, ControlPublisher, ControlState

if TYPE_CHECKING:
    from .live_session import LiveSession

_CACHE_SIZE = 64
_dict_cache: dict[int, tuple[object, dict]] = {}  # id(obj) -> (obj, its dict form)
# What each node session last applied, to say what changed (sessions are weakly held).
_applied: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _dict_of(obj, make) -> dict:
    """``make(obj)``, once per object (the object is held, so its id is not reused)."""
    cached = _dict_cache.get(id(obj))
    if cached is not None and cached[0] is obj:
        return cached[1]
    if len(_dict_cache) >= _CACHE_SIZE:
        _dict_cache.clear()
    data = make(obj)
    _dict_cache[id(obj)] = (obj, data)
    return data


def _lens_dict(lens: LensCalibration) -> dict:
    return json.loads(lens.to_json())


def _dict_or_none(obj) -> dict | None:
    return None if obj is None else _dict_of(obj, type(obj).to_dict)


def state_of(session: LiveSession) -> ControlState:
    """What the operator's ``session`` publishes: each character's tables (with its
    rig's edit revision) and profile (where known), the delays (frames), the lens
    calibration, the method and the drive target."""
    tables, revisions, profiles = {}, {}, {}
    for character in session.characters:
        performer = character.performer
        if character.profile is not None:
            profiles[performer] = _dict_of(character.profile, type(character.profile).to_dict)
        character_tables = character.tables
        if character_tables is not None:
            tables[performer] = _dict_of(character_tables, type(character_tables).to_dict)
            revisions[performer] = character.rig_tables_revision
    return ControlState(
        tables=tables,
        tables_revisions=revisions,
        profiles=profiles,
        delays=session.delays,
        lens=_dict_of(session.lens, _lens_dict),
        method=RetargetMethod(session.method),
        target=DriveTarget(session.target),
    )


def apply_state(session: LiveSession, state: ControlState) -> list[str]:
    """Put ``state`` onto a render node's ``session`` (the main thread's: the tick calls
    it) and return what changed, one line each, for the node's log. Only what differs
    from the state this session last applied is set; a profile or tables for a
    performer bound to no rig here is said once and not applied. A new profile, method
    or target reads the rig afresh on the next solve (as an operator's change does);
    tables applied here replace the node rig's own from then on (its stored tables,
    single precision, are no longer read: ``LiveCharacter.follow_rig_tables``)."""
    before = _applied.get(session)
    changes = []
    for performer in sorted(set(state.profiles) | set(state.tables)):
        character = session.character_for(performer)
        profile = state.profiles.get(performer)
        tables = state.tables.get(performer)
        old_profile = before.profiles.get(performer) if before else None
        old_tables = before.tables.get(performer) if before else None
        if character is None:
            if (profile, tables) != (old_profile, old_tables):
                changes.append(f"performer {performer}: bound to no rig here, not applied")
            continue
        if before is None:  # the first state: held against what the node has
            old_profile = _dict_or_none(character.profile)
            old_tables = _dict_or_none(character.tables)
        if profile is not None and profile != old_profile:
            character.profile = state.profile_of(performer)
            character.forget_scene()
            changes.append(f"profile of performer {performer} ({character.profile.name!r})")
        if tables is not None and tables != old_tables:
            character.follow_rig_tables = False  # the operator's, to the last bit
            character.tables = state.tables_of(performer)
            revision = state.tables_revisions.get(performer, 0)
            changes.append(f"tables of performer {performer} (operator's revision {revision})")
    changes += _apply_session_wide(session, state, before)
    _applied[session] = state
    return changes


def _apply_session_wide(session: LiveSession, state: ControlState, before) -> list[str]:
    changes = []
    if state.delays != session.delays:
        session.delays = state.delays
        d = state.delays
        changes.append(
            f"delays body {d.body_frames:g}, camera {d.camera_frames:g}, "
            f"lens {d.lens_frames:g} frames"
        )
    old_lens = before.lens if before is not None else _dict_of(session.lens, _lens_dict)
    if state.lens != old_lens:
        session.lens = state.lens_calibration()
        changes.append("lens calibration")
    rebuild = False
    if state.method != session.method:
        session.method = state.method
        changes.append(f"method {state.method.value}")
        rebuild = True
    if state.target != session.target:
        session.target = state.target
        changes.append(f"target {state.target.value}")
        rebuild = True
    if rebuild:
        session.forget_scene()  # the solver and channel plan are made for method and target
    return changes


def publish_control(session: LiveSession) -> None:
    """The operator's end of a tick (``session.control`` a :class:`ControlPublisher`):
    publish what this tick left the session holding (its rig read, its tables made),
    at once when it changed, else repeated every 0.5 s. Never raises: a state too big
    for a datagram is said in ``session.status.control`` and the tick goes on."""
    control = session.control
    if not isinstance(control, ControlPublisher):
        return
    try:
        control.publish(state_of(session))
    except ControlError as error:
        session.status.control = f"control: not published: {error}"


def apply_control(session: LiveSession) -> list[str]:
    """A render node's start of a tick (``session.control`` a
    :class:`ControlListener`): apply the listener's newest state when it is new, so the
    frame this tick solves already shows it, and put the listener's counts in
    ``session.status.control``. Returns what changed (also kept, with the revision, in
    ``session.control_log``)."""
    control = session.control
    if not isinstance(control, ControlListener):
        return []
    session.status.control = control.stats().describe()
    message = control.latest_message()
    if message is None or message.state is _applied.get(session):
        return []
    changes = apply_state(session, message.state)
    session.control_log.extend(f"revision {message.revision}: {line}" for line in changes)
    del session.control_log[: -CONTROL_LOG_LINES or None]
    return changes


CONTROL_LOG_LINES = 200  # a node's log of applied changes keeps the newest this many
