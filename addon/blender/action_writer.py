"""Write whole animation channels into a slotted (layered) action, fast.

Blender 4.4 introduced slotted actions; 5.0 removed the legacy ``Action.fcurves``. This
writes through the layered API on all of 4.4, 4.5 and 5.0: action -> slot (one per
animated ID) -> layer -> keyframe strip -> channelbag -> F-curves, and always assigns
``animation_data.action_slot`` explicitly.

Keys go in with a handful of C calls per channel instead of one Python call per key (the
slow path of every mocap tool we know). Linear keys at whole, consecutive frames (a bake)
go in as Blender's own baked samples: ``convert_to_samples`` makes the curve's sample
array, one ``foreach_set("co", ...)`` fills it (plain floats, copied directly), and
``convert_to_keyframes`` turns the samples into LINEAR keys and computes their handles
with the same function ``fcurve.update()`` calls (``BKE_fcurve_handles_recalc``), so every
key is what ``keyframe_points.add`` + ``foreach_set`` + ``update()`` gives, for about two
thirds of the time: that ``co`` goes through a setter call per key. Other keys go in the
general way.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import bpy
import numpy as np


@dataclass(frozen=True)
class Channel:
    """One animated property element: ``data_path``[``index``], keyed in ``group``."""

    data_path: str
    index: int
    group: str


def _interpolation_code(name: str) -> int:
    items = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items
    return items[name].value


def new_slotted_action(
    name: str, target: bpy.types.ID, slot_name: str | None = None
) -> tuple[bpy.types.Action, bpy.types.ActionSlot, bpy.types.ActionChannelbag]:
    """A new action with one slot for ``target``, one layer and one keyframe strip.

    Returns (action, slot, channelbag). The action is not yet assigned.
    """
    action = bpy.data.actions.new(name)
    slot = action.slots.new(id_type=target.id_type, name=slot_name or target.name)
    layer = action.layers.new("Capture")
    strip = layer.strips.new(type="KEYFRAME")
    channelbag = strip.channelbag(slot, ensure=True)
    return action, slot, channelbag


def assign_action(
    target: bpy.types.ID, action: bpy.types.Action, slot: bpy.types.ActionSlot
) -> None:
    """Make ``action`` the active action of ``target`` with ``slot`` set explicitly."""
    anim = target.animation_data or target.animation_data_create()
    anim.action = action
    anim.action_slot = slot


def write_channels(
    channelbag: bpy.types.ActionChannelbag,
    channels: Iterable[Channel],
    frames: np.ndarray,
    values: np.ndarray,
    interpolation: str = "LINEAR",
) -> list[bpy.types.FCurve]:
    """Key every channel at ``frames``: ``values`` is (n_frames, n_channels).

    ``frames`` are scene frame numbers (float). Interpolation defaults to LINEAR: exact
    between captured samples and no handle computation for tens of thousands of keys.
    """
    channels = list(channels)
    values = np.asarray(values, dtype=np.float32)
    if values.shape != (len(frames), len(channels)):
        raise ValueError(
            f"values have shape {values.shape}; expected ({len(frames)}, {len(channels)})"
        )
    return write_curves(channelbag, channels, frames, values.T, interpolation)


def write_curves(
    channelbag: bpy.types.ActionChannelbag,
    channels: Iterable[Channel],
    frames: np.ndarray,
    columns: np.ndarray,
    interpolation: str = "LINEAR",
) -> list[bpy.types.FCurve]:
    """:func:`write_channels` with the values curve by curve: ``columns`` is
    (n_channels, n_frames) (float32 best: what the keys hold, so no copy is made)."""
    channels = list(channels)
    frames = np.asarray(frames, dtype=np.float32)
    columns = np.asarray(columns, dtype=np.float32)
    if columns.shape != (len(channels), len(frames)):
        raise ValueError(
            f"columns have shape {columns.shape}; expected ({len(channels)}, {len(frames)})"
        )
    groups: dict[str, bpy.types.ActionGroup] = {g.name: g for g in channelbag.groups}
    coordinates = np.empty((len(frames), 2), dtype=np.float32)
    coordinates[:, 0] = frames
    flat = coordinates.ravel()
    write = _write_samples if _as_samples(frames, interpolation) else _write_keys
    interpolation_codes = None
    if write is _write_keys:
        # uint8: the keys' own type (BezTriple.ipo), which foreach_set copies without a
        # conversion per key (int32 costs about 20 times more)
        code = _interpolation_code(interpolation)
        interpolation_codes = np.full(len(frames), code, np.uint8)
    curves = []
    for column, channel in zip(columns, channels, strict=True):
        group = groups.get(channel.group)
        if group is None:
            group = groups[channel.group] = channelbag.groups.new(channel.group)
        curve = channelbag.fcurves.find(channel.data_path, index=channel.index)
        if curve is not None:
            channelbag.fcurves.remove(curve)
        curve = channelbag.fcurves.new(channel.data_path, index=channel.index)
        curve.group = group
        coordinates[:, 1] = column
        write(curve, flat, frames, interpolation_codes)
        curves.append(curve)
    return curves


def _as_samples(frames: np.ndarray, interpolation: str) -> bool:
    """Whether keys at ``frames`` can go in as baked samples (:func:`_write_samples`):
    LINEAR, at least two (a single key keeps the handles ``add`` gives it), on consecutive
    whole frames."""
    if interpolation != "LINEAR" or len(frames) < 2 or not float(frames[0]).is_integer():
        return False
    return bool(np.array_equal(frames, frames[0] + np.arange(len(frames), dtype=np.float32)))


def _write_samples(curve, flat, frames, _interpolation_codes) -> None:
    """Keys at consecutive whole ``frames`` through Blender's baked samples: the curve
    sampled (one key first, as an empty curve has nothing to sample) over the frames
    [first, first + n), the samples overwritten with ``flat`` (n (frame, value) pairs)
    and turned into LINEAR keys, their handles computed (see the module docstring)."""
    start = int(frames[0])
    stop = start + len(frames)
    curve.keyframe_points.add(1)
    curve.convert_to_samples(start, stop)
    samples = curve.sampled_points
    if len(samples) != len(frames):  # a Blender whose sample range differs: the usual way
        curve.convert_to_keyframes(start, start + len(samples))
        curve.keyframe_points.clear()
        codes = np.full(len(frames), _interpolation_code("LINEAR"), np.uint8)
        _write_keys(curve, flat, frames, codes)
        return
    samples.foreach_set("co", flat)
    curve.convert_to_keyframes(start, stop)


def _write_keys(curve, flat, frames, interpolation_codes) -> None:
    """Keys at any ``frames``: added, ``co`` and interpolation set, then sorted and their
    handles computed by ``fcurve.update()``."""
    points = curve.keyframe_points
    points.add(len(frames))
    points.foreach_set("co", flat)
    points.foreach_set("interpolation", interpolation_codes)
    curve.update()


def pose_bone_channels(
    bone_names: Iterable[str], *, rotation: bool = True, location: bool = False
) -> list[Channel]:
    """Channels for pose bones: quaternion (w, x, y, z) and/or location (x, y, z)."""
    out: list[Channel] = []
    for name in bone_names:
        base = f'pose.bones["{name}"]'
        if location:
            out.extend(Channel(f"{base}.location", i, name) for i in range(3))
        if rotation:
            out.extend(Channel(f"{base}.rotation_quaternion", i, name) for i in range(4))
    return out


def channelbag_for(target: bpy.types.ID) -> bpy.types.ActionChannelbag | None:
    """The channelbag of ``target``'s assigned action and slot, if any (read side)."""
    anim = target.animation_data
    if anim is None or anim.action is None or anim.action_slot is None:
        return None
    for layer in anim.action.layers:
        for strip in layer.strips:
            bag = strip.channelbag(anim.action_slot)
            if bag is not None:
                return bag
    return None
