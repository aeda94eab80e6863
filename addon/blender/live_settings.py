"""The live session's settings (``Scene.lucy.live``) to and from the objects they describe.

Plain functions the operators call: a :class:`.live_session.LiveSession` from the
settings, the lens calibration from and into them (and as a JSON preset file), the
performer profile stored in the .blend.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import bpy

from ...common import urls
from ...common.files import FileReadError, read_text_file
from ...common.take import new_take_path as new_take_path_in
from ...common.timecode import Rate, Timecode
from ..core.bindings import (
    PerformerBinding,
    check_bindings,
    load_bindings,
    save_bindings,
)
from ..core.delays import LiveDelays
from ..core.lens import EncoderRange, LensCalibration, LensTable, LensTableError
from ..core.methods import DriveTarget, RetargetMethod
from ..core.profile import PerformerProfile
from ..program.control import ControlPublisher
from .live_session import LiveSession

TAKE_SLATE = "take"  # the slate of the add-on's takes (the bridge's --slate default)


def lens_from_settings(live) -> LensCalibration:
    """The studio camera's calibration as the settings describe it."""
    default = LensCalibration()
    tables = json.loads(live.lens_tables_json) if live.lens_tables_json else {}
    try:
        focal = LensTable.from_json(tables["focal_length"]) if tables else default.focal_length
        focus = LensTable.from_json(tables["focus_distance"]) if tables else default.focus_distance
    except KeyError as error:
        raise LensTableError(f"stored lens tables lack {error}") from None
    return LensCalibration(
        zoom_range=EncoderRange(live.zoom_min, live.zoom_max),
        focus_range=EncoderRange(live.focus_min, live.focus_max),
        focal_length=focal,
        focus_distance=focus,
        sensor_width_mm=live.sensor_width,
        mount_offset_m=tuple(live.mount_offset),
        nodal_shift=LensTable(
            "zoom -> entrance pupil shift (m)", (0.0, 1.0), (0.0, live.nodal_shift_tele)
        ),
    )


def store_lens(live, lens: LensCalibration) -> None:
    """Write a lens calibration into the settings (the nodal shift as its tele end)."""
    live.zoom_min, live.zoom_max = lens.zoom_range.minimum, lens.zoom_range.maximum
    live.focus_min, live.focus_max = lens.focus_range.minimum, lens.focus_range.maximum
    live.sensor_width = lens.sensor_width_mm
    live.mount_offset = lens.mount_offset_m
    live.nodal_shift_tele = float(lens.nodal_shift(1.0))
    live.lens_tables_json = json.dumps(
        {
            "focal_length": lens.focal_length.to_json(),
            "focus_distance": lens.focus_distance.to_json(),
        }
    )


def save_lens_preset(live, path: str | Path) -> Path:
    """The settings' lens calibration as a JSON preset file."""
    path = Path(bpy.path.abspath(str(path)))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(lens_from_settings(live).to_json())
    return path


def load_lens_preset(live, path: str | Path) -> LensCalibration:
    """Read a JSON preset into the settings; ``LensTableError`` names what is wrong."""
    path = Path(bpy.path.abspath(str(path)))
    try:
        text = read_text_file(path, "lens preset")
    except FileReadError as error:
        raise LensTableError(str(error)) from None
    try:
        lens = LensCalibration.from_json(text)
    except LensTableError as error:
        raise LensTableError(f"{path}: {error}") from None
    store_lens(live, lens)
    return lens


def stored_profile(live) -> PerformerProfile | None:
    """The performer profile kept in the .blend, if any. Parsed once per stored text: the
    Live panel and the Save Profile button's poll ask on every redraw."""
    return _profile_from_json(live.profile_json) if live.profile_json else None


@functools.lru_cache(maxsize=4)
def _profile_from_json(text: str) -> PerformerProfile:
    # PerformerProfile is frozen, so the one parsed instance can be shared.
    return PerformerProfile.from_dict(json.loads(text))


def store_profile(live, profile: PerformerProfile) -> None:
    live.profile_json = json.dumps(profile.to_dict(), sort_keys=True)


def session_from_settings(scene: bpy.types.Scene) -> LiveSession:
    """A live session (not started) configured by ``scene.lucy.live``."""
    live = scene.lucy.live
    rig = live.rig or next((o for o in scene.objects if o.type == "ARMATURE"), None)
    if rig is None:
        raise ValueError("no rig: build Lucy or pick an armature in Lucy > Live > Rig")
    group = live.address if urls.is_multicast(live.address) else None
    bindings = bindings_from_settings(live, rig.name)  # checked: one rig per performer
    session = LiveSession(
        rig.name,
        stored_profile(live),
        performer=live.performer,
        port=live.port,
        address=live.address,
        multicast_group=group,
        method=live.method,
        target=live.target,
        delays=LiveDelays(live.body_delay, live.camera_delay, live.lens_delay),
        lens=lens_from_settings(live),
        drive_camera=live.drive_camera,
        camera_name=live.camera.name if live.camera else None,
    )
    session.follow = follow_settings  # edits reach the running session every tick
    session.lens_settings_key = _lens_key(live)
    if live.control_address:  # the render nodes' control channel
        session.control = ControlPublisher(live.control_address, live.control_port)
    profiles = {item.performer: item.profile_json for item in live.performers}
    for binding in bindings:
        if binding.performer != live.performer:
            text = profiles.get(binding.performer)
            session.bind(binding.rig, binding.performer, _profile_from_json(text) if text else None)
    return session


def _lens_key(live) -> tuple:
    """Every setting the lens calibration is made of (cheap to compare each tick)."""
    return (
        live.zoom_min,
        live.zoom_max,
        live.focus_min,
        live.focus_max,
        live.sensor_width,
        tuple(live.mount_offset),
        live.nodal_shift_tele,
        live.lens_tables_json,
    )


def follow_settings(session: LiveSession, scene: bpy.types.Scene) -> None:
    """A running session made from the settings takes their edits (called first in every
    tick, so within one tick): the three delays, the lens calibration (rebuilt only when
    one of its settings changed), Drive Camera, Camera, and the method and drive target
    (each rig prepared again for them). Address, port and the
    performers' rigs cannot change under a running session (Stop, then Start). A lens
    setting that does not make a calibration keeps the one in use and says so in
    ``session.status.settings_error`` (the body goes on)."""
    live = scene.lucy.live
    delays = LiveDelays(live.body_delay, live.camera_delay, live.lens_delay)
    if delays != session.delays:
        session.delays = delays
    session.drive_camera = live.drive_camera
    method, target = RetargetMethod(live.method), DriveTarget(live.target)
    if (method, target) != (session.method, session.target):
        session.method, session.target = method, target
        session.forget_scene()  # each rig prepared again, with the new solver or target
    camera = live.camera.name if live.camera else None
    if camera is not None and camera != session.camera.camera_name:
        session.camera.camera_name = camera
    key = _lens_key(live)
    if key == session.lens_settings_key:
        return
    session.lens_settings_key = key
    try:
        lens = lens_from_settings(live)
    except (LensTableError, ValueError, TypeError) as error:
        session.status.settings_error = f"lens settings not applied: {error}"
        return
    session.status.settings_error = ""
    session.lens = lens


def store_profiles(scene: bpy.types.Scene, session: LiveSession) -> None:
    """Keep every character's profile in the .blend: the first in the live settings, the
    others on their Performers rows."""
    live = scene.lucy.live
    rows = {item.performer: item for item in live.performers}
    for character in session.characters:
        if character.profile is None:
            continue
        if character is session.primary:
            store_profile(live, character.profile)
        elif character.performer in rows:
            rows[character.performer].profile_json = json.dumps(
                character.profile.to_dict(), sort_keys=True
            )


def bindings_from_settings(live, first_rig: str | None = None) -> list[PerformerBinding]:
    """The settings' performer bindings: ``live.performer`` drives ``first_rig`` (default
    Lucy > Live > Rig), then the Performers list; ``BindingError`` names a performer or
    rig bound twice or a row without a rig."""
    first_rig = first_rig or (live.rig.name if live.rig else None)
    bindings = [PerformerBinding(live.performer, first_rig)] if first_rig else []
    for index, item in enumerate(live.performers):
        if item.rig is None:
            raise ValueError(f"Performers row {index + 1} (performer {item.performer}): no rig")
        bindings.append(PerformerBinding(item.performer, item.rig.name))
    return check_bindings(bindings)


def save_bindings_preset(live, path: str | Path) -> Path:
    """The settings' performer bindings as a JSON preset file."""
    return save_bindings(bindings_from_settings(live), Path(bpy.path.abspath(str(path))))


def load_bindings_preset(scene: bpy.types.Scene, path: str | Path) -> list[PerformerBinding]:
    """Read a bindings preset into the settings: the lowest performer drives Rig, the
    others fill the Performers list. ``BindingError`` names the file and what is wrong,
    including a rig the preset names that this file does not have (nothing is changed
    then)."""
    from ..core.bindings import BindingError

    path = Path(bpy.path.abspath(str(path)))
    bindings = load_bindings(path)
    missing = [
        b.rig for b in bindings if getattr(bpy.data.objects.get(b.rig), "type", None) != "ARMATURE"
    ]
    if missing:
        raise BindingError(f"{path}: no armature named {', '.join(map(repr, missing))} here")
    live = scene.lucy.live
    live.performers.clear()
    if bindings:
        live.performer = bindings[0].performer
        live.rig = bpy.data.objects[bindings[0].rig]
    for binding in bindings[1:]:
        item = live.performers.add()
        item.performer = binding.performer
        item.rig = bpy.data.objects[binding.rig]
    return bindings


def new_take_path(scene: bpy.types.Scene, timecode: Timecode | None = None) -> Path:
    """A fresh take file in the settings' take folder (a temporary one for an unsaved
    file whose folder is relative), named by slate and timecode as the bridge names its
    takes (``take_HH-MM-SS-FF.take``, ``common.take.take_file_name``): ``timecode`` is
    the bridge's studio timecode now (``BridgeStatusListener.timecode_now``); without it
    (no bridge status), the local time of day at 30 fps, which is what a bridge on its
    default clock shows."""
    import tempfile
    import time

    folder = scene.lucy.live.take_folder or "//takes/"
    if folder.startswith("//") and not bpy.data.filepath:
        base = Path(tempfile.gettempdir()) / "lucy-takes"
    else:
        base = Path(bpy.path.abspath(folder))
    base.mkdir(parents=True, exist_ok=True)
    if timecode is None:
        now_ns = time.time_ns()
        local_ns = now_ns + time.localtime(now_ns // 1_000_000_000).tm_gmtoff * 1_000_000_000
        timecode = Timecode.from_unix_ns(local_ns, Rate.FPS_30)
    return new_take_path_in(base, TAKE_SLATE, timecode)
