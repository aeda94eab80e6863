"""The streaming bake: block by block, it writes exactly the keys of a whole-take solve."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from .test_bake import record

pytestmark = pytest.mark.blender


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    path = tmp_path_factory.mktemp("takes") / "blocks.take"
    record("sim://calisthenics?height=1.75&seed=5&speed=max", path, 20.0)
    return path


def _keys(bpy, ext_module, arm):
    """Every curve's (data_path, index) -> its keys' co (K, 2) as stored; every key is
    LINEAR."""
    bag = ext_module("addon.blender.action_writer").channelbag_for(arm)
    linear = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
    out = {}
    for curve in bag.fcurves:
        co = np.empty(2 * len(curve.keyframe_points), dtype=np.float32)
        curve.keyframe_points.foreach_get("co", co)
        out[curve.data_path, curve.array_index] = co.reshape(-1, 2)
        interpolation = np.empty(len(curve.keyframe_points), dtype=np.int32)
        curve.keyframe_points.foreach_get("interpolation", interpolation)
        assert set(interpolation.tolist()) == {linear}, curve.data_path
    return out


@pytest.mark.parametrize(
    ("method", "target"), [("tables", "fk"), ("tables", "ik"), ("naive", "fk")]
)
def test_blocks_write_exactly_the_keys_of_one_block(
    bpy, lucy_rig, ext_module, take, method, target
):
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(method=method, target=target, fps=30, start_frame=1)
    scene = bpy.context.scene
    whole = bake.bake_take(
        take, lucy_rig, scene, options, report=lambda *_: None, block_frames=10**6
    )
    expected = _keys(bpy, ext_module, lucy_rig)
    # 601 frames in blocks of the least size: three boundaries, a longer last block
    blocks = bake.bake_take(take, lucy_rig, scene, options, report=lambda *_: None, block_frames=1)
    got = _keys(bpy, ext_module, lucy_rig)
    assert whole.frames == blocks.frames == 601
    assert got.keys() == expected.keys() and len(got) > 100
    for channel, co in expected.items():
        assert np.array_equal(got[channel], co), channel


def test_blocks_key_the_whole_take_solve(bpy, lucy_rig, ext_module, take):
    """The streamed keys are the whole-take reference (``solve_take`` then ``channels``
    on all frames at once) rounded to the keys' float32."""
    bake = ext_module("addon.blender.bake")
    rig_channels = ext_module("addon.core.rig_channels")
    options = bake.BakeOptions(target="fk", fps=30, start_frame=1)
    bake.bake_take(
        take, lucy_rig, bpy.context.scene, options, report=lambda *_: None, block_frames=5
    )
    got = _keys(bpy, ext_module, lucy_rig)
    character = ext_module("addon.blender.character").character_from_armature(lucy_rig)
    arrays = ext_module("addon.take_io").load_take(take)
    _, pose, _, _, _ = bake.solve_take(arrays, 30, character, options, None)
    rig = ext_module("addon.blender.rig_pose").rig_arrays(lucy_rig)
    deform = {b.name for b in lucy_rig.data.bones if b.use_deform}
    deform |= {character.bone_names[i] for i in character.roles.values()}
    plan = rig_channels.build_channel_plan(
        character, rig.names, rig.rest, rig.parents, deform, "fk"
    )
    rotation, location = rig_channels.channels(plan, pose)
    frames = np.arange(1, len(pose) + 1, dtype=np.float32)
    checked = 0
    for i, b in enumerate(plan.rotated):
        for k in range(4):
            co = got[f'pose.bones["{rig.names[b]}"].rotation_quaternion', k]
            assert np.array_equal(co[:, 0], frames)
            assert np.array_equal(co[:, 1], rotation[:, i, k].astype(np.float32))
            checked += 1
    for i, b in enumerate(plan.located):
        for k in range(3):
            co = got[f'pose.bones["{rig.names[b]}"].location', k]
            assert np.array_equal(co[:, 1], location[:, i, k].astype(np.float32))
            checked += 1
    assert checked == len(got) - 4  # all but the four IK/FK switches


def test_block_bounds_cover_the_take_with_no_short_block(ext_module):
    bake = ext_module("addon.blender.bake")
    least = bake.MIN_BLOCK_FRAMES
    assert bake.block_bounds(100, 1024) == [(0, 100)]
    assert bake.block_bounds(2048, 1024) == [(0, 1024), (1024, 2048)]
    assert bake.block_bounds(2049, 1024) == [(0, 1024), (1024, 2049)]
    assert bake.block_bounds(601, 1) == [(0, least), (least, 2 * least), (2 * least, 601)]
    for total in (1, least, 5 * least + 1, 10_000):
        bounds = bake.block_bounds(total, 1)
        assert bounds[0][0] == 0 and bounds[-1][1] == total
        assert all(a[1] == b[0] for a, b in itertools.pairwise(bounds))
        assert all(stop - start >= min(least, total) for start, stop in bounds)


class _Counting:
    """A stand-in solver that counts its blocks and fails at ``fail_at`` (a block index)."""

    def __init__(self, fail_at: int | None = None) -> None:
        self.solved = 0
        self.fail_at = fail_at

    def solve(self, samples, path="auto", fingers=True):
        if self.solved == self.fail_at:
            raise ValueError(f"block {self.solved} cannot be solved")
        self.solved += 1
        return len(samples)


class _Resampler:
    grid = np.arange(0.0, 100.0, 0.1)

    def block(self, start, stop):
        return np.zeros((stop - start, 7, 3)), np.zeros((stop - start, 7, 4)), None


def test_the_solver_thread_hands_over_every_block_in_order(ext_module):
    bake = ext_module("addon.blender.bake")
    bounds = bake.block_bounds(1000, 160)
    with bake.SolvedBlocks(_Counting(), _Resampler(), bounds) as blocks:
        got = [(start, stop, n) for start, stop, n, _samples in blocks]
    assert got == [(a, b, b - a) for a, b in bounds]
    assert blocks.busy_s > 0.0 and blocks.wall_s > 0.0
    assert not blocks.running


def test_an_error_on_the_solver_thread_is_raised_in_the_bake(ext_module):
    bake = ext_module("addon.blender.bake")
    bounds = bake.block_bounds(1000, 160)
    with (
        pytest.raises(ValueError, match="block 2 cannot be solved"),
        bake.SolvedBlocks(_Counting(fail_at=2), _Resampler(), bounds) as blocks,
    ):
        list(blocks)


def test_leaving_the_bake_early_stops_the_solver_thread(ext_module):
    bake = ext_module("addon.blender.bake")
    solver = _Counting()
    bounds = bake.block_bounds(10_000, 160)
    with bake.SolvedBlocks(solver, _Resampler(), bounds) as blocks:
        next(iter(blocks))
    # The worker stopped a few blocks ahead (the hand-over holds two), not at the end.
    assert not blocks.running
    assert solver.solved <= 4 < len(bounds)
