"""One live frame on Python floats: the fast path of both solvers' ``solve`` at N = 1.

Live driving solves one frame per call. The vectorised pipelines
(:meth:`.retarget.Retargeter.solve`, :meth:`.retarget.NaiveRetargeter.solve`) then
spend nearly all their time in numpy's per-call cost (~300 calls on arrays of a few
elements, ~1.9 ms), so for N = 1 they run this module instead: the same stages in the
same order on tuples of floats (:mod:`.scalar`), about 0.25 ms. It shares the solver's
state objects (hold, One Euro filters, foot planter, planting speed) through their
one-frame ``step`` methods, so a stream may mix single frames and batches, and reads the
solver's current tables each frame (rows captured live apply at once). Everything that
depends only on the profile, character and options is converted to floats once, in
``__init__``. Units: metres, seconds, radians; quaternions (w, x, y, z); Blender axes.

Keep it in step with the vectorised solvers: each stage names the method it mirrors, and
``tests/addon/core/test_live_frame_equivalence.py`` solves takes both ways (frame by
frame and at once, with several option sets) and requires every pose output to agree to
1e-9 (they differ by rounding only, ~1e-14).
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

import numpy as np

from ...body import FOOT_L, HAND_L, HEAD, NECK, WAIST, SensorSamples
from . import scalar as s
from .normalise import _MIRROR

if TYPE_CHECKING:
    from .retarget import CharacterPose, NaiveRetargeter, Retargeter

_FORWARD = (0.0, -1.0, 0.0)
_DOWN = (0.0, 0.0, -1.0)


def _vectors(array) -> list[tuple[float, ...]]:
    """Rows of a (K, D) array as tuples of floats."""
    return [
        tuple(row)
        for row in np.asarray(array, dtype=float).reshape(-1, np.shape(array)[-1]).tolist()
    ]


def _rest(limb) -> tuple[list[list[tuple]], list[tuple]]:
    """A :class:`~.ik.RestLimb` as floats: unit (upper, lower) rest bones per side and the
    rest bend normal per side."""
    return [_vectors(bones) for bones in limb.bones], [tuple(n[0]) for n in limb.normal.tolist()]


class _LiveFrame:
    """What both live solvers share: sensors to segments, spine, elbows, assembly."""

    def __init__(self, solver) -> None:
        from . import quaternions as quat
        from .retarget import ELBOW_DOWN_BIAS, ELBOW_REFERENCE_AXIS

        self.solver = solver
        p = solver.profile
        self.mount_conjugates = [s.conjugate(q) for q in _vectors(p.sensor_orientations)]
        self.sensor_offsets = _vectors(p.sensor_positions)
        self.spine_steps = _vectors(solver._spine_steps)
        self.elbow_axis = tuple(quat.unit(ELBOW_REFERENCE_AXIS).tolist())
        self.elbow_bend = tuple(solver._ELBOW_BEND.tolist())
        self.elbow_down = float(ELBOW_DOWN_BIAS)
        self.bone_count = len(solver.character.bone_names)
        self._prepare_fingers()

    def _prepare_fingers(self) -> None:
        """_PipelineBase._prepare_strain as floats: which solved rotation each solver bone
        takes, and per strain-driven bone (parent first) its parent, hinge axis and
        (channel, radians at full curl) bends."""
        solver = self.solver
        p = solver.profile
        self.assembly = list(
            zip(solver._assembly_bones.tolist(), solver._assembly_sources.tolist(), strict=True)
        )
        self.strain_open = p.strain_open.tolist()
        span = p.strain_closed - p.strain_open
        self.strain_span = span.tolist()
        # A zero span divides by zero: numpy gives inf or NaN there, floats would raise.
        self.fingers_on_floats = bool(np.all(span != 0))
        angles = solver._curl_to_angle
        self.finger_bones = []
        for bones, parents, columns in solver._strain_levels:
            for bone, parent, col in zip(
                bones.tolist(), parents.tolist(), range(columns.start, columns.stop), strict=True
            ):
                bends = [(ch, float(angles[ch, col])) for ch in np.flatnonzero(angles[:, col])]
                # The unit hinge axis, divided as quaternions.from_axis_angle divides it.
                axis = tuple(solver._strain_axes[col].tolist())
                length = s.norm(axis)
                unit_axis = tuple(a / length for a in axis) if length >= 1e-12 else None
                self.finger_bones.append((bone, parent, unit_axis, bends))

    def _segments(self, frames: SensorSamples, time_s: float):
        """_PipelineBase._segments: segment orientations and attention points (7 each)."""
        solver = self.solver
        positions, sensor_q = solver._hold.step(frames)
        seg_q = [
            s.multiply(tuple(q), m) for q, m in zip(sensor_q, self.mount_conjugates, strict=True)
        ]
        pelvis = seg_q[WAIST]
        twist = s.positive_w(s.multiply(s.conjugate(pelvis), seg_q[NECK]))
        if solver._twist_filter is not None:
            (twist,) = solver._twist_filter.step([list(twist)], time_s, (4,))
            twist = s.normalise(tuple(twist))
        seg_q[NECK] = s.multiply(pelvis, twist)
        points = [
            s.sub(tuple(pos), s.rotate(q, off))
            for pos, q, off in zip(positions, seg_q, self.sensor_offsets, strict=True)
        ]
        return seg_q, points

    def _filtered(self, points, body, time_s: float):
        """_PipelineBase._filtered: waist and ankles in the studio, ``body`` points as the
        chest sees them; writes the filtered waist and ankles into ``points``."""
        solver = self.solver
        grounded = [points[WAIST], points[FOOT_L], points[FOOT_L + 1]]
        if solver._point_filter is not None:
            both = solver._point_filter.step([*grounded, *body], time_s, (3 + len(body), 3))
            grounded = [tuple(v) for v in both[:3]]
            body = [tuple(v) for v in both[3:]]
        points[WAIST], points[FOOT_L], points[FOOT_L + 1] = grounded
        return grounded, body

    def _spine(self, seg_q, waist):
        """_PipelineBase._spine: rotations (hips, spine, chest, neck, head), hips, neck."""
        pelvis, chest, head_q = seg_q[WAIST], seg_q[NECK], seg_q[HEAD]
        spine_q = [pelvis, s.slerp(pelvis, chest, 0.5), chest, s.slerp(chest, head_q, 0.5), head_q]
        steps = [
            s.rotate(spine_q[b], off) for b, off in zip((0, 0, 1, 2), self.spine_steps, strict=True)
        ]
        hips = s.add(waist, steps[0])
        neck = s.add(s.add(s.add(hips, steps[1]), steps[2]), steps[3])
        return spine_q, hips, neck

    def _elbow_direction(self, chest, shoulder_to_wrist, side: int):
        """_PipelineBase._elbow_directions for one arm (left, or the right mirrored in X)."""
        mirror = -1.0 if side else 1.0
        local = s.rotate_inverse(chest, shoulder_to_wrist)
        local = (local[0] * mirror, local[1], local[2])
        out = s.swing_bend_direction(local, self.elbow_axis, self.elbow_bend)
        out = (out[0] * mirror, out[1], out[2] - self.elbow_down)
        return s.rotate(chest, out)

    @staticmethod
    def _limb_rotations(limb, rest, side: int):
        bones, normals = rest
        root, middle, end, normal, _reached = limb
        return s.limb_rotations(root, middle, end, normal, bones[side], normals[side])

    def _rotations(self, frames, spine_q, arm_rot, leg_rot, hand_q, foot_q) -> np.ndarray:
        """_PipelineBase._assemble then _fingers: the pose's rotations (1, B, 4)."""
        solver = self.solver
        solved = [
            *spine_q,
            arm_rot[0][0],
            arm_rot[1][0],
            arm_rot[0][1],
            arm_rot[1][1],
            *hand_q,
            leg_rot[0][0],
            leg_rot[1][0],
            leg_rot[0][1],
            leg_rot[1][1],
            *foot_q,
        ]
        if not self.fingers_on_floats:
            rotations = np.empty((1, self.bone_count, 4))
            rotations[:] = s.IDENTITY
            rotations[0, solver._assembly_bones] = np.array(solved)[solver._assembly_sources]
            solver._fingers(frames, rotations)
            return rotations
        # _fingers: curl per channel, bend angle per bone, each bone turned from its parent
        # (all bones as floats, then one array: numpy would cost more per bone than this).
        strain = frames.strain[0].tolist()
        channels = min(len(strain), len(self.strain_open))
        curl = []
        for raw, open_raw, span in zip(
            strain[:channels], self.strain_open[:channels], self.strain_span[:channels], strict=True
        ):
            x = (raw - open_raw) / span
            curl.append(min(max(x, 0.0), 1.0))
        # Channels the frame lacks bend nothing (numpy drops their rows: the same sums).
        curl += [0.0] * (len(self.strain_open) - channels)
        world = [s.IDENTITY] * self.bone_count
        for bone, source in self.assembly:
            world[bone] = solved[source]
        sin, cos, multiply = math.sin, math.cos, s.multiply
        for bone, parent, axis, bends in self.finger_bones:
            angle = 0.0
            for channel, full in bends:
                angle += curl[channel] * full
            if angle == 0.0 or axis is None:
                # An unbent bone (or no hinge axis): the identity turn, its parent's rotation.
                world[bone] = world[parent]
                continue
            half = 0.5 * angle
            sine = sin(half)
            world[bone] = multiply(
                world[parent], (cos(half), axis[0] * sine, axis[1] * sine, axis[2] * sine)
            )
        # np.fromiter over the flattened floats: half the cost of np.array on 62 tuples.
        flat = itertools.chain.from_iterable(world)
        return np.fromiter(flat, float, 4 * self.bone_count).reshape(1, self.bone_count, 4)


class LiveTablesSolver(_LiveFrame):
    """Everything the live path of a :class:`~.retarget.Retargeter` needs, as floats,
    prepared once; :meth:`solve` then takes one frame."""

    def __init__(self, solver: Retargeter) -> None:
        from . import quaternions as quat
        from .retarget import KNEE_REFERENCE_AXIS

        super().__init__(solver)
        p, c = solver.profile, solver.character
        self.perf_palm = _vectors(solver._perf_palm)
        self.palm_offsets = _vectors(solver._palm_offsets)
        # Normalisation: (relative - root) * mirror / length, per extremity and axis.
        self.perf_norm = self._limb_frames(solver.perf_frames)
        self.char_norm = self._limb_frames(solver.char_frames)
        self.leg_ratio = solver.leg_ratio
        self.waist_z_ratio = float(c.waist[2] / p.waist_height)
        self.head_offset = tuple(solver._spine_offsets["head"].tolist())
        self.neck_offset = tuple(solver._spine_offsets["neck"].tolist())
        self.perf_ankle_height = float(p.segments["ankle_height"])
        self.ankle_height = float(solver._ankle_height)
        self.foot_points = [_vectors(points) for points in solver._foot_points]
        self.hip_offsets = _vectors(solver._rest_limbs["leg"][0] - solver._hip_rest)
        self.shoulder_offsets = _vectors(solver._rest_limbs["arm"][0] - c.neck_base)
        # (upper, lower) segment lengths per side, metres.
        self.leg_lengths = np.stack(solver._lengths["leg"], axis=-1).tolist()
        self.arm_lengths = np.stack(solver._lengths["arm"], axis=-1).tolist()
        self.rest_leg = _rest(solver._rest_frames["leg"])
        self.rest_arm = _rest(solver._rest_frames["arm"])
        # Knee direction rule (Retargeter._knee_directions).
        self.knee_axis = tuple(quat.unit(KNEE_REFERENCE_AXIS).tolist())
        self.knee_bend = tuple(solver._KNEE_BEND.tolist())
        # Contact refinement.
        self.perf_hip_offsets = [tuple(p.offsets[f"hip.{side}"].tolist()) for side in "LR"]
        self.touch_perf_seg = solver._touch_perf_seg.tolist()
        self.touch_perf_off = _vectors(solver._touch_perf_off)
        self.touch_char_slot = solver._touch_char_slot.tolist()
        self.touch_char_off = _vectors(solver._touch_char_off)
        self.char_shoulder_offsets = _vectors(solver._shoulder_offsets)
        self.jaw_offset = tuple(solver._jaw_offset.tolist())
        self.thigh, self.shank = float(p.segments["thigh"]), float(p.segments["shank"])

    @staticmethod
    def _limb_frames(frames):
        mirror = _MIRROR.tolist()
        roots = frames.roots.tolist()
        lengths = frames.lengths.tolist()
        return [(roots[e], mirror[e], lengths[e]) for e in range(5)]

    # ----------------------------------------------------------------------------------
    def solve(self, frames: SensorSamples) -> CharacterPose:
        """The pose of one frame (``len(frames) == 1``), as ``Retargeter.solve`` gives."""
        from .retarget import CharacterPose

        solver = self.solver
        opts = solver.options
        fl = opts.floor
        time_s = float(frames.times_s[0])

        seg_q, points = self._segments(frames, time_s)
        pelvis, chest = seg_q[WAIST], seg_q[NECK]
        hand_q = seg_q[HAND_L : HAND_L + 2]
        foot_q = seg_q[FOOT_L : FOOT_L + 2]
        neck = points[NECK]
        palms = [s.add(points[HAND_L + i], s.rotate(hand_q[i], self.perf_palm[i])) for i in (0, 1)]
        body = [s.rotate_inverse(chest, s.sub(v, neck)) for v in (*palms, points[HEAD])]
        grounded, body = self._filtered(points, body, time_s)
        waist, ankles = grounded[0], grounded[1:]

        # Tables.
        relative = [
            body[0],
            body[1],
            s.rotate_inverse(pelvis, s.sub(ankles[0], waist)),
            s.rotate_inverse(pelvis, s.sub(ankles[1], waist)),
            body[2],
        ]
        normalised = [
            (value - root[a]) * mirror[a] / length
            for rel, (root, mirror, length) in zip(relative, self.perf_norm, strict=True)
            for a, value in enumerate(rel)
        ]
        values = solver.tables.evaluate_one(normalised)
        mapped = [
            tuple(values[3 * e + a] * mirror[a] * length + root[a] for a in range(3))
            for e, (root, mirror, length) in enumerate(self.char_norm)
        ]

        # Root and spine (_spine).
        char_waist = (
            waist[0] * self.leg_ratio,
            waist[1] * self.leg_ratio,
            waist[2] * self.waist_z_ratio,
        )
        spine_q, hips, char_neck = self._spine(seg_q, char_waist)
        head_target = s.rotate(chest, mapped[4])
        head_now = s.rotate(spine_q[3], self.head_offset)
        spine_q[3] = s.multiply(s.from_two_vectors(head_now, head_target), spine_q[3])

        # Legs and floor.
        ankle_targets = [list(s.add(char_waist, s.rotate(pelvis, mapped[2 + i]))) for i in (0, 1)]
        lift = [ankles[i][2] - self.perf_ankle_height for i in (0, 1)]
        char_lift = [x * self.leg_ratio for x in lift]
        for i in (0, 1):
            floor_weight = 1.0 - s.smoothstep((char_lift[i] - 0.5 * fl.floor_band) / fl.floor_band)
            floor_z = self.ankle_height + max(char_lift[i], 0.0)
            ankle_targets[i][2] += floor_weight * (floor_z - ankle_targets[i][2])
        foot_q = [  # flatten_on_floor
            s.slerp(q, s.yaw_only(q), 1.0 - s.smoothstep(max(char_lift[i], 0.0) / fl.flat_band))
            for i, q in enumerate(foot_q)
        ]
        planted = self._planted(ankles, lift, time_s)
        if opts.plant_feet:
            xy = solver._planter.step([t[:2] for t in ankle_targets], planted, time_s)
            for i in (0, 1):
                ankle_targets[i][0], ankle_targets[i][1] = xy[i]
                if planted[i]:
                    ankle_targets[i][2] = self.ankle_height
        for i in (0, 1):  # keep_above_floor
            z = ankle_targets[i][2]
            lowest = min(z + s.rotate(foot_q[i], point)[2] for point in self.foot_points[i])
            ankle_targets[i][2] = z + max(0.0, -lowest)
        ankle_targets = [tuple(t) for t in ankle_targets]
        legs = []
        for i in (0, 1):
            hip_joint = s.add(hips, s.rotate(pelvis, self.hip_offsets[i]))
            local = s.rotate_inverse(pelvis, s.sub(ankle_targets[i], hip_joint))
            swing = s.swing_bend_direction(local, self.knee_axis, self.knee_bend)
            toes = s.rotate_inverse(pelvis, s.rotate(foot_q[i], _FORWARD))
            knee_dir = s.rotate(pelvis, s.add(swing, toes))
            legs.append(
                s.two_bone_ik(
                    hip_joint, ankle_targets[i], *self.leg_lengths[i], knee_dir, opts.softness
                )
            )
        leg_rot = [self._limb_rotations(leg, self.rest_leg, i) for i, leg in enumerate(legs)]

        # Hands.
        palm_targets = [s.add(char_neck, s.rotate(chest, mapped[i])) for i in (0, 1)]
        if opts.refine_contacts and solver._touch_perf_seg.size:
            palm_targets = self._refine_contacts(
                palm_targets, palms, seg_q, points, spine_q, hips, char_neck, legs, leg_rot
            )
        arms = []
        for i in (0, 1):
            wrist = s.sub(palm_targets[i], s.rotate(hand_q[i], self.palm_offsets[i]))
            shoulder = s.add(char_neck, s.rotate(chest, self.shoulder_offsets[i]))
            arms.append(
                s.two_bone_ik(
                    shoulder,
                    wrist,
                    *self.arm_lengths[i],
                    self._elbow_direction(chest, s.sub(wrist, shoulder), i),
                    opts.softness,
                )
            )
        arm_rot = [self._limb_rotations(arm, self.rest_arm, i) for i, arm in enumerate(arms)]

        rotations = self._rotations(frames, spine_q, arm_rot, leg_rot, hand_q, foot_q)
        limbs = (*arms, *legs)
        return CharacterPose(
            solver.character,
            rotations,
            np.array([hips]),
            np.array([[limb[2] for limb in limbs]]),
            np.array([[s.pole(*limb[:3]) for limb in limbs]]),
            np.array([planted]),
        )

    def _planted(self, ankles, lift, time_s: float) -> list[bool]:
        """Retargeter._planted for one frame: low and slow (speed from the last frame)."""
        solver = self.solver
        fl = solver.options.floor
        if solver._last_ankles is not None:
            previous = solver._last_ankles.tolist()
            previous_t = solver._last_time
        else:
            previous = ankles
            previous_t = time_s - 1.0
        dt = max(time_s - previous_t, 1e-6)
        solver._last_ankles = np.array(ankles)
        solver._last_time = time_s
        planted = []
        for i in (0, 1):
            dx = ankles[i][0] - previous[i][0]
            dy = ankles[i][1] - previous[i][1]
            speed = math.sqrt(dx * dx + dy * dy) / dt
            planted.append(bool(lift[i] < fl.contact_height and speed < fl.contact_speed))
        return planted

    def _refine_contacts(
        self, targets, palms, seg_q, points, spine_q, hips, char_neck, legs, leg_rot
    ):
        """Retargeter._refine_contacts for one frame."""
        radius = self.solver.options.contact_radius
        scale = self.solver.height_ratio
        # The performer's landmarks (its pelvis, chest, head and thighs).
        perf_origin = [points[WAIST], points[NECK], points[HEAD]]
        perf_q = [seg_q[WAIST], seg_q[NECK], seg_q[HEAD]]
        roots, thighs = [], []
        for i in (0, 1):
            hip = s.add(points[WAIST], s.rotate(seg_q[WAIST], self.perf_hip_offsets[i]))
            forward = s.rotate(seg_q[FOOT_L + i], _FORWARD)
            _root, middle, _end, normal, _ = s.two_bone_ik(
                hip, points[FOOT_L + i], self.thigh, self.shank, forward, 0.0
            )
            thigh_axis = s.sub(middle, hip)
            front = s.unit(s.cross(thigh_axis, normal))
            roots.append(hip)
            thighs.append(s.frame_rotation(_DOWN, _FORWARD, s.unit(thigh_axis), front))
        perf_origin += roots
        perf_q += thighs
        perf_lm = [
            s.add(perf_origin[k], s.rotate(perf_q[k], off))
            for k, off in zip(self.touch_perf_seg, self.touch_perf_off, strict=True)
        ]
        gaps = [[s.sub(palm, lm) for lm in perf_lm] for palm in palms]
        distances = [[s.norm(g) for g in palm_gaps] for palm_gaps in gaps]
        # Strength from the nearest landmark. A palm out of reach of every landmark keeps
        # its target exactly (target + 0 * anything finite): skip the character's side.
        strengths = [s.smoothstep(1.0 - min(d) / radius) for d in distances]
        if strengths[0] > 0.0 or strengths[1] > 0.0:
            targets = self._draw_to_landmarks(
                targets, gaps, distances, strengths, spine_q, hips, char_neck, legs, leg_rot
            )
        # Palm to palm: both move symmetrically about their midpoint.
        gap = s.sub(palms[0], palms[1])
        weight = s.smoothstep(1.0 - s.norm(gap) / radius)
        middle = tuple(0.5 * (targets[0][a] + targets[1][a]) for a in range(3))
        wanted_l = s.add(middle, s.scale(gap, 0.5 * scale))
        wanted_r = s.sub(middle, s.scale(gap, 0.5 * scale))
        return [
            tuple(targets[0][a] + weight * (wanted_l[a] - targets[0][a]) for a in range(3)),
            tuple(targets[1][a] + weight * (wanted_r[a] - targets[1][a]) for a in range(3)),
        ]

    def _draw_to_landmarks(
        self, targets, gaps, distances, strengths, spine_q, hips, char_neck, legs, leg_rot
    ):
        """The palm targets drawn towards the character's landmarks (shares by inverse
        square distance, so the touched landmark alone decides at contact)."""
        radius = self.solver.options.contact_radius
        scale = self.solver.height_ratio
        # The character's landmarks, from the bones solved so far.
        chest_q, neck_q, head_q = spine_q[2], spine_q[3], spine_q[4]
        chest_head = s.sub(char_neck, s.rotate(chest_q, self.neck_offset))
        head_head = s.add(char_neck, s.rotate(neck_q, self.head_offset))
        slot_origin = [
            hips,
            chest_head,
            head_head,
            legs[0][0],
            legs[1][0],
            *(s.add(chest_head, s.rotate(chest_q, off)) for off in self.char_shoulder_offsets),
            s.add(head_head, s.rotate(head_q, self.jaw_offset)),
        ]
        slot_q = [
            spine_q[0],
            chest_q,
            head_q,
            leg_rot[0][0],
            leg_rot[1][0],
            chest_q,
            chest_q,
            head_q,
        ]
        char_lm = [
            s.add(slot_origin[k], s.rotate(slot_q[k], off))
            for k, off in zip(self.touch_char_slot, self.touch_char_off, strict=True)
        ]
        out = []
        for i in (0, 1):
            target, strength = targets[i], strengths[i]
            if strength == 0.0:
                out.append(target)
                continue
            shares = [s.smoothstep(1.0 - d / radius) / (d * d + 1e-8) for d in distances[i]]
            total = max(sum(shares), 1e-12)
            goal = [0.0, 0.0, 0.0]
            for share, lm, gap in zip(shares, char_lm, gaps[i], strict=True):
                share = share / total
                for a in range(3):
                    goal[a] += share * (lm[a] + gap[a] * scale)
            out.append(tuple(target[a] + strength * (goal[a] - target[a]) for a in range(3)))
        return out


class LiveNaiveSolver(_LiveFrame):
    """The live path of a :class:`~.retarget.NaiveRetargeter` (the baseline): the
    performer's own joint angles on the character, targets and poles by forward
    kinematics of the limb bones only (the whole skeleton is left to ``bone_heads``)."""

    def __init__(self, solver: NaiveRetargeter) -> None:
        super().__init__(solver)
        p, c = solver.profile, solver.character
        self.height_ratio = solver.height_ratio
        self.shoulder_offsets = [tuple(p.offsets[f"shoulder.{side}"].tolist()) for side in "LR"]
        self.hip_offsets = [tuple(p.offsets[f"hip.{side}"].tolist()) for side in "LR"]
        self.arm_lengths = (float(p.segments["upper_arm"]), float(p.segments["forearm"]))
        self.leg_lengths = (float(p.segments["thigh"]), float(p.segments["shank"]))
        self.rest_arm = _rest(solver._perf_rest["arm"])
        self.rest_leg = _rest(solver._perf_rest["leg"])
        # Forward kinematics (CharacterPose.bone_heads) of the limb chains and the bones
        # between them and the hips, parent first: (bone, parent or -1 for "placed
        # from the hips", rest offset from that parent's head or from the hips' head).
        r = c.roles
        self.chains = [
            [r[f"{upper}.{side}"], r[f"{lower}.{side}"], r[f"{end}.{side}"]]
            for upper, lower, end in (("upper_arm", "forearm", "hand"), ("thigh", "shin", "foot"))
            for side in "LR"
        ]
        hips = r["hips"]
        needed: set[int] = set()
        for bone in (b for chain in self.chains for b in chain):
            while bone not in needed:
                needed.add(bone)
                parent = int(c.parents[bone])
                if parent < 0 or bone == hips:
                    break
                bone = parent
        self.fk = []
        for bone in sorted(needed):
            parent = int(c.parents[bone])
            if parent < 0 or bone == hips:
                self.fk.append(
                    (bone, -1, tuple((c.rest_heads[bone] - c.rest_heads[hips]).tolist()))
                )
            else:
                offset = c.rest_heads[bone] - c.rest_heads[parent]
                self.fk.append((bone, parent, tuple(offset.tolist())))
        self.fk_parents = sorted({parent for _b, parent, _o in self.fk if parent >= 0})

    def solve(self, frames: SensorSamples) -> CharacterPose:
        """The pose of one frame, as ``NaiveRetargeter.solve`` gives."""
        from .retarget import CharacterPose

        time_s = float(frames.times_s[0])
        seg_q, points = self._segments(frames, time_s)
        chest = seg_q[NECK]
        hand_q = seg_q[HAND_L : HAND_L + 2]
        foot_q = seg_q[FOOT_L : FOOT_L + 2]
        wrists = [s.rotate_inverse(chest, s.sub(points[HAND_L + i], points[NECK])) for i in (0, 1)]
        _grounded, wrists = self._filtered(points, wrists, time_s)
        for i in (0, 1):
            points[HAND_L + i] = s.add(points[NECK], s.rotate(chest, wrists[i]))
        arms, legs = [], []
        for i in (0, 1):  # _performer_arms, _performer_legs
            shoulder = s.add(points[NECK], s.rotate(chest, self.shoulder_offsets[i]))
            wrist = points[HAND_L + i]
            bend = self._elbow_direction(chest, s.sub(wrist, shoulder), i)
            arms.append(s.two_bone_ik(shoulder, wrist, *self.arm_lengths, bend, 0.0))
            hip = s.add(points[WAIST], s.rotate(seg_q[WAIST], self.hip_offsets[i]))
            forward = s.rotate(seg_q[FOOT_L + i], _FORWARD)
            legs.append(s.two_bone_ik(hip, points[FOOT_L + i], *self.leg_lengths, forward, 0.0))
        arm_rot = [self._limb_rotations(arm, self.rest_arm, i) for i, arm in enumerate(arms)]
        leg_rot = [self._limb_rotations(leg, self.rest_leg, i) for i, leg in enumerate(legs)]
        char_waist = s.scale(points[WAIST], self.height_ratio)
        spine_q, hips, _neck = self._spine(seg_q, char_waist)
        rotations = self._rotations(frames, spine_q, arm_rot, leg_rot, hand_q, foot_q)
        # Targets and poles where the copied angles put the limbs.
        parent_q = dict(
            zip(self.fk_parents, map(tuple, rotations[0, self.fk_parents].tolist()), strict=True)
        )
        heads = {}
        for bone, parent, offset in self.fk:
            if parent < 0:
                heads[bone] = s.add(hips, offset)
            else:
                heads[bone] = s.add(heads[parent], s.rotate(parent_q[parent], offset))
        limbs = [[heads[b] for b in chain] for chain in self.chains]
        return CharacterPose(
            self.solver.character,
            rotations,
            np.array([hips]),
            np.array([[limb[2] for limb in limbs]]),
            np.array([[s.pole(*limb) for limb in limbs]]),
            np.zeros((1, 2), bool),
        )
