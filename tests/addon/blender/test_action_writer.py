"""The action writer: keys at whole, consecutive frames go in as Blender's baked samples
and come out exactly as keys added, set and updated one curve at a time would."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.blender

PROPERTIES = [
    "co",
    "handle_left",
    "handle_right",
    "interpolation",
    "handle_left_type",
    "handle_right_type",
    "select_control_point",
    "select_left_handle",
    "select_right_handle",
    "easing",
    "type",
    "back",
    "amplitude",
    "period",
]


def _keys(curve) -> dict:
    points = curve.keyframe_points
    out = {}
    for name in PROPERTIES:
        width = 2 if name in ("co", "handle_left", "handle_right") else 1
        values = np.empty(width * len(points), np.float64)
        points.foreach_get(name, values)
        out[name] = values
    return out


def _reference(bpy, frames, column):
    """The keys as ``add`` + ``foreach_set`` + ``update()`` make them."""
    action = bpy.data.actions.new("reference")
    slot = action.slots.new(id_type="OBJECT", name="reference")
    bag = action.layers.new("Layer").strips.new(type="KEYFRAME").channelbag(slot, ensure=True)
    curve = bag.fcurves.new("location", index=0)
    points = curve.keyframe_points
    points.add(len(frames))
    points.foreach_set("co", np.column_stack((frames, column)).astype(np.float32).ravel())
    linear = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
    points.foreach_set("interpolation", np.full(len(frames), linear, np.uint8))
    curve.update()
    return _keys(curve)


@pytest.mark.parametrize(
    "frames",
    [
        np.arange(1, 2001, dtype=np.float32),  # a bake: the baked-samples path
        np.arange(-5, 300, dtype=np.float32),
        np.array([1.0], np.float32),
        np.arange(1, 400, dtype=np.float32) + 0.5,  # not whole frames: the general path
        np.array([1, 2, 4, 5], np.float32),  # not consecutive: the general path
    ],
    ids=["bake", "from-negative", "one", "half-frames", "gap"],
)
def test_keys_are_those_of_add_set_and_update(bpy, empty_scene, ext_module, frames):
    aw = ext_module("addon.blender.action_writer")
    rng = np.random.default_rng(7)
    columns = np.cumsum(rng.standard_normal((3, len(frames))), axis=1).astype(np.float32)
    columns[2] = 0.25  # a constant curve (an IK/FK switch)
    target = bpy.data.objects.new("Target", None)
    action, slot, bag = aw.new_slotted_action("written", target)
    channels = [aw.Channel("location", i, "Object Transforms") for i in range(3)]
    curves = aw.write_curves(bag, channels, frames, columns)
    assert [len(c.keyframe_points) for c in curves] == [len(frames)] * 3
    for curve, column in zip(curves, columns, strict=True):
        got, expected = _keys(curve), _reference(bpy, frames, column)
        for name in PROPERTIES:
            assert np.array_equal(got[name], expected[name]), name
        assert len(curve.sampled_points) == 0
    assert action.layers[0].strips[0].channelbag(slot) == bag
