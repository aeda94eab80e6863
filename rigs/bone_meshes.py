"""Procedural bone meshes for Lucy, one mesh per armature bone (numpy only, no bpy).

Each mesh is built in the rest pose, in world coordinates (metres, Blender axes, Lucy
facing -Y), from a few primitives: lathes (bodies of revolution with an elliptical
section: long bones, vertebrae, phalanges), ellipsoids (cranium, carpals, patella) and
swept tubes (ribs, clavicles, mandible, pelvic brim). The rig builder parents each mesh
rigidly to its bone: a skeleton needs no skin weights.

The whole skeleton is a few thousand faces, like the seed paper's 4,300-polygon
character; ``DETAIL`` scales every primitive's resolution.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .lucy_layout import FINGERS, LucyLayout

DETAIL = 1.0  # multiplies the number of sides of every primitive


@dataclass
class MeshData:
    """Vertices (V, 3) in metres and polygons as tuples of vertex indices."""

    vertices: list[np.ndarray] = field(default_factory=list)
    faces: list[tuple[int, ...]] = field(default_factory=list)
    _count: int = 0

    def add(self, vertices: np.ndarray, faces: list[tuple[int, ...]]) -> None:
        offset = self._count
        self.vertices.append(np.asarray(vertices, dtype=float))
        self.faces.extend(tuple(i + offset for i in f) for f in faces)
        self._count += len(vertices)

    def vertex_array(self) -> np.ndarray:
        if not self.vertices:
            return np.zeros((0, 3))
        return np.concatenate(self.vertices, axis=0)


def _sides(n: int) -> int:
    return max(3, round(n * DETAIL))


def _frame(axis: np.ndarray, up_hint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal (u, v, w) with w along ``axis`` and u as close to ``up_hint`` as can be."""
    w = axis / np.linalg.norm(axis)
    hint = np.asarray(up_hint, dtype=float)
    if abs(np.dot(hint / np.linalg.norm(hint), w)) > 0.95:
        hint = np.array([1.0, 0.0, 0.0]) if abs(w[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = hint - np.dot(hint, w) * w
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    return u, v, w


def _ring_faces(rings: int, sides: int, start_pole: bool, end_pole: bool) -> list[tuple]:
    """Quads between consecutive rings of ``sides`` vertices, with fans to optional poles.

    Vertex order: [start pole], ring 0 .. ring rings-1, [end pole].
    """
    faces: list[tuple[int, ...]] = []
    base = 1 if start_pole else 0
    for r in range(rings - 1):
        a0 = base + r * sides
        a1 = a0 + sides
        for s in range(sides):
            s1 = (s + 1) % sides
            faces.append((a0 + s, a0 + s1, a1 + s1, a1 + s))
    if start_pole:
        faces.extend((0, base + (s + 1) % sides, base + s) for s in range(sides))
    if end_pole:
        pole = base + rings * sides
        last = base + (rings - 1) * sides
        faces.extend((last + s, last + (s + 1) % sides, pole) for s in range(sides))
    return faces


def lathe(
    start,
    end,
    profile: list[tuple[float, float]],
    sides: int = 8,
    up_hint=(0.0, 0.0, 1.0),
    flatten: float = 1.0,
) -> tuple[np.ndarray, list[tuple]]:
    """A body of revolution from ``start`` to ``end`` (metres).

    ``profile`` lists (t, radius): t from 0 at ``start`` to 1 at ``end``. The ends are
    closed by poles on the axis. ``flatten`` scales the section along the second frame
    axis (an elliptical section, e.g. flat ribs or a broad vertebral body).
    """
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    u, v, _ = _frame(end - start, up_hint)
    sides = _sides(sides)
    angles = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring_dirs = np.cos(angles)[:, None] * u + flatten * np.sin(angles)[:, None] * v
    verts = [start]
    for t, radius in profile:
        centre = start + (end - start) * t
        verts.extend(centre + radius * ring_dirs)
    verts.append(end)
    return np.array(verts), _ring_faces(len(profile), sides, True, True)


def ellipsoid(
    centre, radii, axes=None, rings: int = 6, sides: int = 10
) -> tuple[np.ndarray, list[tuple]]:
    """An ellipsoid with semi-axes ``radii`` (metres) along the columns of ``axes``."""
    centre = np.asarray(centre, dtype=float)
    axes = np.eye(3) if axes is None else np.asarray(axes, dtype=float)
    sides = _sides(sides)
    polar = np.linspace(0, np.pi, rings + 1)[1:-1]
    azimuth = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    unit = [np.array([0.0, 0.0, -1.0])]
    for p in polar[::-1]:
        for a in azimuth:
            unit.append(np.array([np.sin(p) * np.cos(a), np.sin(p) * np.sin(a), -np.cos(p)]))
    unit.append(np.array([0.0, 0.0, 1.0]))
    unit = np.array(unit) * np.asarray(radii, dtype=float)
    verts = centre + unit @ axes.T
    return verts, _ring_faces(len(polar), sides, True, True)


def tube(
    points, radius, sides: int = 6, up_hint=(0.0, 0.0, 1.0), flatten: float = 1.0
) -> tuple[np.ndarray, list[tuple]]:
    """A tube of ``radius`` (metres, scalar or one per point) swept along a polyline."""
    points = np.asarray(points, dtype=float)
    radii = np.broadcast_to(np.asarray(radius, dtype=float), (len(points),))
    sides = _sides(sides)
    angles = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    verts = [points[0]]
    for i, p in enumerate(points):
        tangent = points[min(i + 1, len(points) - 1)] - points[max(i - 1, 0)]
        u, v, _ = _frame(tangent, up_hint)
        verts.extend(p + radii[i] * (np.cos(a) * u + flatten * np.sin(a) * v) for a in angles)
    verts.append(points[-1])
    return np.array(verts), _ring_faces(len(points), sides, True, True)


# --- profiles: (t along the bone, radius in metres) ---------------------------------------


def long_bone_profile(length: float, shaft: float, head: float, foot: float) -> list:
    """A long bone: rounded proximal end ``head``, narrow shaft, broad distal end ``foot``."""
    del length
    return [
        (0.01, head * 0.55),
        (0.05, head),
        (0.12, head * 0.8),
        (0.25, shaft * 1.1),
        (0.5, shaft),
        (0.75, shaft * 1.1),
        (0.88, foot * 0.8),
        (0.95, foot),
        (0.99, foot * 0.55),
    ]


def phalanx_profile(radius: float) -> list:
    return [(0.05, radius * 0.9), (0.5, radius * 0.7), (0.95, radius * 0.85)]


def vertebra(centre, axis_dir, radius: float, height: float, spine_back) -> list:
    """A vertebral body (short broad cylinder) with a spinous process pointing back."""
    centre = np.asarray(centre, dtype=float)
    axis_dir = np.asarray(axis_dir, dtype=float) / np.linalg.norm(axis_dir)
    body = lathe(
        centre - axis_dir * height / 2,
        centre + axis_dir * height / 2,
        [(0.0, radius * 0.9), (0.5, radius * 0.8), (1.0, radius * 0.9)],
        sides=8,
        up_hint=(1.0, 0.0, 0.0),
        flatten=0.8,
    )
    back = np.asarray(spine_back, dtype=float)
    process = lathe(
        centre + back * radius * 0.8,
        centre + back * radius * 2.6 - axis_dir * height * 0.6,
        [(0.2, radius * 0.3), (0.8, radius * 0.2)],
        sides=4,
    )
    return [body, process]


def _rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _mirror(parts: list, mirror: bool) -> list:
    """Mirror primitive parts in X (right side from left), flipping face winding."""
    if not mirror:
        return parts
    out = []
    for verts, faces in parts:
        v = np.array(verts, dtype=float)
        v[:, 0] *= -1
        out.append((v, [tuple(reversed(f)) for f in faces]))
    return out


def build_bone_meshes(layout: LucyLayout) -> dict[str, MeshData]:
    """Every bone mesh of the skeleton, keyed by the name of the bone that carries it."""
    meshes: dict[str, MeshData] = {}

    def put(bone: str, parts: list) -> None:
        mesh = meshes.setdefault(bone, MeshData())
        for verts, faces in parts:
            mesh.add(verts, faces)

    def head_tail(name: str) -> tuple[np.ndarray, np.ndarray]:
        b = layout.bone(name)
        return np.asarray(b.head), np.asarray(b.tail)

    back = np.array([0.0, 1.0, 0.0])

    # Skull: a small brain case (about 400 cc inside), a prognathic face, a brow ridge.
    _, vertex = head_tail("head")
    skull_base, _ = head_tail("head")
    cranium_centre = np.array([0.0, 0.012, vertex[2] - 0.065])
    put(
        "head",
        [
            ellipsoid(cranium_centre, (0.054, 0.068, 0.065), rings=12, sides=20),
            # The prognathic face overlaps the brain case in front and below.
            ellipsoid(
                (0.0, -0.038, skull_base[2] + 0.035), (0.037, 0.045, 0.042), rings=8, sides=14
            ),
            # Brow ridge above the orbits.
            tube(
                [
                    (-0.035, -0.045, skull_base[2] + 0.064),
                    (0.0, -0.058, skull_base[2] + 0.066),
                    (0.035, -0.045, skull_base[2] + 0.064),
                ],
                0.005,
                sides=6,
            ),
            tube(
                [(0.05, 0.0, skull_base[2] + 0.035), (0.047, -0.04, skull_base[2] + 0.035)],
                0.006,
                sides=5,
            ),
            tube(
                [(-0.05, 0.0, skull_base[2] + 0.035), (-0.047, -0.04, skull_base[2] + 0.035)],
                0.006,
                sides=5,
            ),
        ],
    )
    jaw_head, chin = head_tail("jaw")
    mandible = [
        (0.042, jaw_head[1] + 0.005, jaw_head[2]),
        (0.044, jaw_head[1] - 0.01, chin[2] + 0.012),
        (0.035, chin[1] + 0.03, chin[2] + 0.002),
        (0.0, chin[1], chin[2]),
        (-0.035, chin[1] + 0.03, chin[2] + 0.002),
        (-0.044, jaw_head[1] - 0.01, chin[2] + 0.012),
        (-0.042, jaw_head[1] + 0.005, jaw_head[2]),
    ]
    put("jaw", [tube(mandible, 0.008, sides=8, flatten=1.6)])

    # Vertebral column: cervical, thoracic and lumbar bodies along their bones.
    def column(bone: str, count: int, radius: float) -> None:
        head, tail = head_tail(bone)
        axis = tail - head
        parts = []
        for i in range(count):
            centre = head + axis * ((i + 0.5) / count) + back * 0.035
            parts.extend(vertebra(centre, axis, radius, np.linalg.norm(axis) / count * 0.7, back))
        put(bone, parts)

    column("neck", 4, 0.010)
    column("spine", 5, 0.016)
    column("chest", 6, 0.013)

    # Rib cage, funnel-shaped as in Australopithecus: narrow at the top, wide at the bottom.
    _, chest_top = head_tail("chest")
    rib_parts = []
    for i in range(9):
        f = i / 8
        z = chest_top[2] - 0.012 - f * 0.13
        half_width = 0.045 + 0.062 * f**0.8
        depth = 0.055 + 0.02 * f
        theta = np.linspace(0.08, np.pi * (0.8 - 0.2 * f), 7)
        drop = 0.02 + 0.02 * f
        for side in (1.0, -1.0):
            pts = np.stack(
                [
                    side * half_width * np.sin(theta),
                    -0.01 + depth * np.cos(theta),
                    z - drop * theta / np.pi,
                ],
                axis=1,
            )
            rib_parts.append(tube(pts, 0.005, sides=5, flatten=0.6))
    rib_parts.append(
        lathe(
            (0.0, -0.072, chest_top[2] - 0.02),
            (0.0, -0.07, chest_top[2] - 0.12),
            [(0.1, 0.012), (0.5, 0.014), (0.9, 0.008)],
            sides=6,
            up_hint=(1.0, 0.0, 0.0),
            flatten=0.35,
        )
    )
    put("chest", rib_parts)

    # Pelvis: broad, flared iliac blades, the pelvic brim (inlet 132 x 75 mm), sacrum.
    hips_head, hips_tail = head_tail("hips")
    pelvis_parts = []
    for side in (1.0, -1.0):
        axes = _rotation_z(side * np.radians(-38.0))
        pelvis_parts.append(
            ellipsoid(
                (side * 0.078, 0.008, hips_head[2] + 0.055),
                (0.05, 0.009, 0.042),
                axes=axes,
                rings=5,
                sides=10,
            )
        )
        pelvis_parts.append(
            tube(
                [
                    (side * 0.07, 0.01, hips_head[2] + 0.04),
                    (side * 0.07, 0.005, hips_head[2]),
                    (side * 0.05, -0.02, hips_head[2] - 0.03),
                    (side * 0.012, -0.045, hips_head[2] - 0.01),
                ],
                0.009,
                sides=6,
            )
        )
    theta = np.linspace(0, 2 * np.pi, 13)[:-1]
    brim = np.stack(
        [
            0.066 * np.sin(theta),
            0.005 + 0.0375 * np.cos(theta),
            hips_head[2] + 0.035 + 0.015 * np.cos(theta),
        ],
        axis=1,
    )
    brim = np.concatenate([brim, brim[:1]], axis=0)
    pelvis_parts.append(tube(brim, 0.006, sides=5))
    pelvis_parts.append(
        lathe(
            (0.0, 0.045, hips_tail[2] - 0.005),
            (0.0, 0.06, hips_head[2] - 0.005),
            [(0.05, 0.028), (0.5, 0.02), (0.95, 0.008)],
            sides=8,
            up_hint=(1.0, 0.0, 0.0),
            flatten=0.45,
        )
    )
    put("hips", pelvis_parts)

    for side in ("L", "R"):
        mirror = side == "R"

        # Build the left side, mirror it for the right.
        def left(name: str) -> tuple[np.ndarray, np.ndarray]:
            head, tail = head_tail(name.replace(".X", ".L"))
            return head, tail

        parts: dict[str, list] = {}
        sh_head, sh_tail = left("shoulder.X")
        parts["shoulder"] = [
            tube(
                [sh_head, (sh_head + sh_tail) / 2 + np.array([0, -0.01, 0.008]), sh_tail],
                0.006,
                sides=6,
            ),
            ellipsoid(
                (0.072, 0.05, sh_tail[2] - 0.055),
                (0.035, 0.01, 0.05),
                axes=_rotation_z(np.radians(25.0)),
                rings=6,
                sides=10,
            ),
        ]
        ua_head, ua_tail = left("upper_arm.X")
        ua_len = np.linalg.norm(ua_tail - ua_head)
        parts["upper_arm"] = [
            lathe(
                ua_head,
                ua_tail,
                long_bone_profile(ua_len, 0.009, 0.02, 0.017),
                sides=8,
                up_hint=(1, 0, 0),
            ),
        ]
        fa_head, fa_tail = left("forearm.X")
        fa_len = np.linalg.norm(fa_tail - fa_head)
        across = np.array([0.0, -1.0, 0.0]) * 0.011
        parts["forearm"] = [
            lathe(
                fa_head - across * 0.4,
                fa_tail - across,
                long_bone_profile(fa_len, 0.006, 0.01, 0.013),
                sides=7,
            ),
            lathe(
                fa_head + across * 0.6,
                fa_tail + across * 0.3,
                long_bone_profile(fa_len, 0.0055, 0.013, 0.007),
                sides=7,
            ),
        ]
        wrist, knuckle = left("hand.X")
        hand_parts = [
            ellipsoid(wrist + (knuckle - wrist) * 0.18, (0.009, 0.017, 0.011), rings=4, sides=8),
        ]
        for finger in FINGERS[1:]:
            f_head, _ = left(f"{finger}.01.X")
            hand_parts.append(
                lathe(wrist + (knuckle - wrist) * 0.3, f_head, phalanx_profile(0.0045), sides=5)
            )
        parts["hand"] = hand_parts
        for finger in FINGERS:
            for i in (1, 2, 3):
                name = f"{finger}.{i:02d}"
                p_head, p_tail = left(f"{name}.X")
                radius = (0.0045 if finger == "thumb" else 0.0038) * (1.0 - 0.12 * (i - 1))
                parts[name] = [lathe(p_head, p_tail, phalanx_profile(radius), sides=5)]
        th_head, th_tail = left("thigh.X")
        th_len = np.linalg.norm(th_tail - th_head)
        parts["thigh"] = [
            lathe(
                th_head + np.array([0.012, 0, -0.02]),
                th_tail,
                long_bone_profile(th_len, 0.011, 0.019, 0.024),
                sides=8,
                up_hint=(1, 0, 0),
            ),
            # The femoral head sits in the acetabulum on a long neck (as in Lucy's femur).
            lathe(
                th_head + np.array([0.018, 0.0, -0.028]),
                th_head,
                [(0.3, 0.009), (0.8, 0.016)],
                sides=7,
            ),
            ellipsoid(
                th_tail + np.array([0.0, -0.026, 0.012]), (0.012, 0.006, 0.014), rings=4, sides=8
            ),
        ]
        sn_head, sn_tail = left("shin.X")
        sn_len = np.linalg.norm(sn_tail - sn_head)
        parts["shin"] = [
            lathe(
                sn_head,
                sn_tail,
                long_bone_profile(sn_len, 0.01, 0.022, 0.014),
                sides=8,
                up_hint=(1, 0, 0),
            ),
            lathe(
                sn_head + np.array([0.018, 0.01, -0.02]),
                sn_tail + np.array([0.02, 0.006, 0]),
                long_bone_profile(sn_len, 0.004, 0.007, 0.007),
                sides=5,
            ),
        ]
        ankle, ball = left("foot.X")
        foot_parts = [
            ellipsoid(
                ankle + np.array([0.0, 0.018, -0.018]), (0.014, 0.03, 0.016), rings=5, sides=8
            ),
            ellipsoid(
                ankle + np.array([0.0, -0.01, -0.01]), (0.015, 0.015, 0.012), rings=4, sides=8
            ),
        ]
        _, toe_tip = left("toe.X")
        for k, offset in enumerate((-0.014, -0.007, 0.0, 0.007, 0.014)):
            start = ankle + np.array([offset * 0.6, -0.025, -0.022])
            end = ball + np.array([offset, 0.0, -0.002])
            foot_parts.append(
                lathe(start, end, phalanx_profile(0.0055 if k == 0 else 0.004), sides=5)
            )
        parts["foot"] = foot_parts
        toe_parts = []
        for k, offset in enumerate((-0.014, -0.007, 0.0, 0.007, 0.014)):
            start = ball + np.array([offset, -0.002, -0.002])
            length = (toe_tip[1] - ball[1]) * (1.0 if k == 0 else 0.8 - 0.08 * k)
            end = start + np.array([0.0, length, -0.002])
            toe_parts.append(
                lathe(start, end, phalanx_profile(0.005 if k == 0 else 0.0035), sides=5)
            )
        parts["toe"] = toe_parts

        # Soles on the floor: the foot and toe bones rest on Z = 0.
        sole = min(v[:, 2].min() for verts in ("foot", "toe") for v, _ in parts[verts])
        for base in ("foot", "toe"):
            parts[base] = [(v - np.array([0.0, 0.0, sole]), f) for v, f in parts[base]]
        for base, prims in parts.items():
            put(f"{base}.{side}", _mirror(prims, mirror))
    return meshes


def face_count(meshes: dict[str, MeshData]) -> int:
    """Total number of polygons over all bone meshes."""
    return sum(len(m.faces) for m in meshes.values())
