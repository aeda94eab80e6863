"""Production rigs (issue 22): real third-party rigs baked by ``lucy bake`` as a user runs
it, with the default target, measured from Blender's evaluated pose and mesh.

The rigs are those of :mod:`tests.real_rigs`: fetched files (skipped by name when absent,
see ``tests/data/rigs/SOURCES.md``) and Blender's own Rigify rig, generated here. Two real
CMU takes are recorded by ``lucy-bridge record`` (``../shared/data/mocap``; skipped when
absent): claps (14_17) and a walk (16_15). Each rig is saved to a .blend once, each take
baked onto it once (module scope). The criteria and goals are
:data:`tests.real_rigs.GOALS`, plus: the action is keyed on the rig's controls where it has
them (Rigify's ``*_fk``/``*_ik``, never ``DEF-``). The character's height and floor come
from its skinned mesh at rest (or Rigify's authored bones), never from imported tails.

A criterion today's code misses is marked ``xfail(strict=True)`` with the number measured
on it, so the fix shows as an XPASS (and the marker goes with the fix).
"""

from __future__ import annotations

import hashlib
import sys

import numpy as np
import pytest

from ... import real_rigs as rr
from ...conftest import mocap_clip_or_skip

pytestmark = pytest.mark.blender

CRITERIA = (
    "clap_gap",
    "knees_forward",
    "elbows_agree",
    "foot_slide",
    "mesh_below_floor",
    "palm_travel",  # the mapped bones move with the take at all
)
SHA256 = {
    "Godette_vrm_v4.vrm": "0b008f60c808eb1c83781c650e654a70d512574932e3867f80609c62d7052c6c",
    "Adventurer.gltf": "538dac49a1f45cec94ed5052739bdbdfb6a0be7ac1319569574bef8ec9cb8eae",
}

# Measured on today's code (commit in docs/production-rigs.md), the same on 5.0 and 4.5:
# what the default target (auto) still misses. Every other criterion passes.
REFUSED = {
    "godette_vrm0": "auto (FK: it has no IK controls)",
    "rigify_generated": "auto (its IK controls)",
    "quaternius_adventurer": (
        "auto (FK: the export dropped its IK constraints; its feet, bones of Root, keyed "
        "with location at the solved ankles)"
    ),
}
# (rig, criterion) -> what it measures today, for a goal not reached (a strict xfail);
# empty: every goal is met on every rig present.
TODAY: dict[tuple[str, str], str] = {}


def _param(rig: str, criterion: str):
    reason = TODAY.get((rig, criterion))
    if reason is None:
        return pytest.param(rig, criterion, id=f"{rig}-{criterion}")
    mark = pytest.mark.xfail(strict=True, reason=f"issue 22: {REFUSED[rig]}; {reason}")
    return pytest.param(rig, criterion, marks=mark, id=f"{rig}-{criterion}")


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    out = tmp_path_factory.mktemp("production_takes")
    clips = {"clap": rr.CLAP_CLIP, "walk": rr.WALK_CLIP}
    made = {}
    for name, relative in clips.items():
        clip = mocap_clip_or_skip(relative)
        made[name] = (clip, rr.record_take(sys.executable, clip, out / f"{name}.take"))
    return made


@pytest.fixture(scope="module")
def rig_files(bpy, lucy_ext, tmp_path_factory):
    """Each available rig saved alone to a .blend (Rigify generated here, once)."""
    out = tmp_path_factory.mktemp("production_rigs")
    files = {}
    for name, rig in rr.RIGS.items():
        if rr.missing_reason(rig) is None:
            files[name] = (out / f"{name}.blend", rr.save_blend(bpy, rig, out / f"{name}.blend"))
    return files


@pytest.fixture(scope="module")
def baked(bpy, lucy_ext, ext_module, rig_files, takes, tmp_path_factory):
    """rig -> take -> the measures of ``lucy bake`` (default target) of that take."""
    out = tmp_path_factory.mktemp("production_baked")
    performers, take_io = ext_module("bridge.performers"), ext_module("addon.take_io")
    results: dict = {}
    for name, (blend, arm_name) in rig_files.items():
        results[name] = {}
        for take_name, (clip, take) in takes.items():
            truth_at = rr.truth_for(performers, take_io, clip, take)
            results[name][take_name] = rr.bake_and_measure(
                bpy, sys.executable, rr.RIGS[name], arm_name, blend, take,
                out / f"{name}_{take_name}.blend", truth_at,
            )  # fmt: skip
    bpy.ops.wm.read_homefile(use_empty=True)
    return results


def _results(baked, rig: str) -> dict:
    reason = rr.missing_reason(rr.RIGS[rig])
    if reason is not None:
        pytest.skip(reason)
    return baked[rig]


def _value(results: dict, criterion: str):
    """The criterion's number over both takes (the worse of the two)."""
    values = []
    for take, result in results.items():
        if "refused" in result:
            pytest.fail(f"lucy bake of the {take} take was refused: {result['refused']}")
        if "error" in result:
            pytest.fail(f"{take} take: {result['error']}")
        values.append(result.get(criterion))
    values = [v for v in values if v is not None]
    if not values:
        return None
    if criterion in (*rr.AT_LEAST, "keyed_on_controls"):
        return min(values)
    return max(values)


@pytest.mark.parametrize("rig", sorted(rr.RIGS))
def test_the_rig_file_is_the_one_documented_and_faces_as_recorded(bpy, lucy_ext, rig):
    """The loader's hand-written anatomy matches the file: the rest hips give the
    facing written down in :mod:`tests.real_rigs` (so the measures' left is the
    character's left)."""
    spec = rr.RIGS[rig]
    reason = rr.missing_reason(spec)
    if reason is not None:
        pytest.skip(reason)
    if spec.file is not None:
        digest = hashlib.sha256(rr.rig_file(spec).read_bytes()).hexdigest()
        assert digest == SHA256[spec.file], f"{spec.file}: sha256 {digest}"
    bpy.ops.wm.read_homefile(use_empty=True)
    arm = rr.load(bpy, spec)
    bones = arm.data.bones
    left = np.array(arm.matrix_world @ bones[spec.bones["thigh.L"]].head_local)
    right = np.array(arm.matrix_world @ bones[spec.bones["thigh.R"]].head_local)
    forward, *_ = rr.body_frame(left[None], right[None])
    assert np.dot(forward[0], spec.facing) > 0.99, (forward, spec.facing)
    floor, height = rr.rest_extent(bpy, arm, spec)
    assert 1.2 < height < 2.1, height
    assert abs(floor) < 0.05, floor
    bpy.ops.wm.read_homefile(use_empty=True)


@pytest.mark.parametrize(
    ("rig", "criterion"), [_param(r, c) for r in sorted(rr.RIGS) for c in CRITERIA]
)
def test_the_default_bake_meets_the_goal(baked, rig, criterion):
    value = _value(_results(baked, rig), criterion)
    if value is None:
        pytest.skip(f"{criterion} is not measurable on {rig} (no mesh, or no such frames)")
    goal, meaning = rr.GOALS[criterion]
    print(f"\n{rig} {criterion}: {value:.4f} (goal {goal}: {meaning})")
    assert rr.passes(criterion, value), f"{rig} {criterion}: {value:.4f}, goal {meaning}"


@pytest.mark.parametrize(
    ("rig", "criterion"), [_param(r, "keyed_on_controls") for r in sorted(rr.RIGS)]
)
def test_the_action_is_keyed_on_the_rigs_controls(baked, rig, criterion):
    results = _results(baked, rig)
    value = _value(results, criterion)
    if value is None:
        pytest.skip(f"{rig} has no controls: its deform bones are keyed")
    assert value, f"{rig}: the action keys bones that are not its controls"
