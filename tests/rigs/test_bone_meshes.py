"""Procedural bone meshes (pure: no Blender)."""

from __future__ import annotations

import numpy as np

from lucy_live.rigs.bone_meshes import build_bone_meshes, ellipsoid, face_count, lathe, tube
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

MESHES = build_bone_meshes(LUCY_LAYOUT)


def test_face_count_like_the_seed_character():
    assert 4000 <= face_count(MESHES) <= 6000


def test_every_deform_bone_carries_bone_geometry():
    deform = {b.name for b in LUCY_LAYOUT.deform_bones}
    assert set(MESHES) == deform


def test_faces_index_their_own_vertices():
    for name, mesh in MESHES.items():
        count = len(mesh.vertex_array())
        for face in mesh.faces:
            assert len(face) in (3, 4), name
            assert len(set(face)) == len(face), name
            assert all(0 <= i < count for i in face), name


def test_skeleton_stands_on_the_floor_at_lucys_height():
    vertices = np.concatenate([m.vertex_array() for m in MESHES.values()])
    assert vertices[:, 2].min() == 0.0  # soles on Z = 0, nothing below
    assert abs(vertices[:, 2].max() - 1.05) < 0.01


def test_meshes_are_deterministic():
    again = build_bone_meshes(LUCY_LAYOUT)
    for name, mesh in MESHES.items():
        assert np.array_equal(mesh.vertex_array(), again[name].vertex_array())
        assert mesh.faces == again[name].faces


def test_primitives_are_closed_surfaces():
    # Every edge of a closed surface is shared by exactly two faces.
    for verts, faces in (
        lathe((0, 0, 0), (0, 0, 1), [(0.2, 0.1), (0.8, 0.1)], sides=6),
        ellipsoid((0, 0, 0), (1, 2, 3), rings=4, sides=6),
        tube([(0, 0, 0), (0, 1, 0), (1, 1, 0)], 0.1, sides=5),
    ):
        edges: dict[tuple[int, int], int] = {}
        for face in faces:
            for a, b in zip(face, face[1:] + face[:1], strict=True):
                key = (min(a, b), max(a, b))
                edges[key] = edges.get(key, 0) + 1
        assert set(edges.values()) == {2}
        assert len(verts) == 1 + max(max(f) for f in faces)
