"""Lucy's proportions and rest-pose layout (pure: no Blender)."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.rigs.lucy_layout import FINGERS, LUCY_LAYOUT, build_layout
from lucy_live.rigs.lucy_proportions import LUCY, Measure

from .lucy_names import CONTROLS, DEFORM_BONES, LANDMARKS


def test_every_proportion_has_unit_and_source():
    for name, value in LUCY.as_dict().items():
        measure = getattr(LUCY, name)
        assert isinstance(measure, Measure)
        assert measure.unit == "m" and measure.source, name
        assert 0.0 < value < 2.0, name


def test_bone_names_and_roles():
    deform = {b.name for b in LUCY_LAYOUT.deform_bones}
    controls = {b.name for b in LUCY_LAYOUT.control_bones}
    assert deform == set(DEFORM_BONES)
    assert controls == set(CONTROLS)
    assert {lm.name for lm in LUCY_LAYOUT.landmarks} == set(LANDMARKS)


def test_parents_come_before_children():
    seen: set[str] = set()
    for bone in LUCY_LAYOUT.bones:
        assert bone.parent is None or bone.parent in seen, bone.name
        seen.add(bone.name)


def test_connected_bones_start_at_their_parent_tail():
    for bone in LUCY_LAYOUT.bones:
        if bone.connected:
            parent = LUCY_LAYOUT.bone(bone.parent)
            assert np.allclose(bone.head, parent.tail), bone.name


@pytest.mark.parametrize(
    ("bone", "length"),
    [
        ("upper_arm.L", LUCY.upper_arm.value),
        ("forearm.L", LUCY.forearm.value),
        ("thigh.L", LUCY.thigh.value),
        ("shin.R", LUCY.shank.value),
    ],
)
def test_segment_lengths_follow_the_proportions(bone, length):
    assert LUCY_LAYOUT.bone(bone).length == pytest.approx(length, abs=1e-9)


def test_humerofemoral_ratio_is_lucys():
    ratio = LUCY_LAYOUT.bone("upper_arm.L").length / LUCY_LAYOUT.bone("thigh.L").length
    assert 0.80 <= ratio <= 0.92


def test_left_and_right_are_mirror_images():
    for bone in LUCY_LAYOUT.bones:
        if bone.name.endswith(".L"):
            twin = LUCY_LAYOUT.bone(bone.name[:-2] + ".R")
            assert np.allclose(twin.head, np.multiply(bone.head, (-1, 1, 1)))
            assert np.allclose(twin.tail, np.multiply(bone.tail, (-1, 1, 1)))


def test_faces_minus_y_standing_on_the_floor():
    ankle = np.array(LUCY_LAYOUT.bone("foot.L").head)
    toe_tip = np.array(LUCY_LAYOUT.bone("toe.L").tail)
    assert toe_tip[1] < ankle[1] - 0.08  # toes point to -Y
    assert LUCY_LAYOUT.landmark("LM-face").position[1] < -0.05  # face in front
    assert LUCY_LAYOUT.bone("hand.L").head[0] > 0  # left side on +X
    assert LUCY_LAYOUT.landmark("LM-head_top").position[2] == pytest.approx(1.05, abs=0.01)
    assert LUCY_LAYOUT.landmark("LM-sole.L").position[2] == 0.0


def test_layout_is_deterministic():
    assert build_layout() == build_layout()


def test_every_ik_chain_names_real_bones():
    names = {b.name for b in LUCY_LAYOUT.bones}
    for chain in LUCY_LAYOUT.ik_chains:
        assert {chain.tip_bone, chain.target, chain.pole, chain.orient_bone} <= names
        # the chain is two bones: the tip's parent is the upper segment
        assert LUCY_LAYOUT.bone(chain.tip_bone).parent in names


def test_expected_names_use_the_layouts_fingers():
    from . import lucy_names

    assert lucy_names.FINGERS == FINGERS
