"""Seven sensors in, the character's pose out: the retargeting pipeline and its baseline.

:class:`Retargeter` (the paper's method and what we add):

1. sensor orientations -> segment orientations (the profile's mounting offsets); the
   chest's orientation is the waist sensor's times a filtered waist-to-neck twist, so
   noise on the neck sensor cannot swing the hands about when the performer turns
   (the paper's weakness, section 2.4): the heading comes from the waist;
2. attention points (sensor offsets removed), One Euro filtered;
3. palms relative to the neck base, feet relative to the waist, head relative to the
   neck base, each in its segment's frame, normalised (:mod:`.normalise`), mapped by the
   correspondence tables (:mod:`.tables`) and denormalised on the character;
4. contact refinement: a palm near one of the performer's own landmarks (or the other
   palm) is drawn, with a weight that fades smoothly with distance, to the same place
   relative to the character's landmark, so a touch stays a touch in any pose;
5. root: the waist moved by the leg-length ratio; spine spread between pelvis and chest;
   the neck aimed at the head table's target;
6. feet: floor-referenced height near the floor, flat and planted while the performer's
   foot is planted, never below the floor; analytic two-bone IK for legs then arms with
   continuous knee and elbow directions (:mod:`.ik`); hands and feet turn as their sensors;
7. fingers and jaw from the strain channels (:mod:`.fingers`).

:class:`NaiveRetargeter` is the baseline in the same API: joint angles found on the
performer's own body (two-bone IK with the performer's segment lengths) copied onto the
character, root scaled by the height ratio (the paper's Fig. 1).

Both are vectorised over frames and keep filter and planting state between calls:
``solve`` one live frame (N = 1) at a time or a whole take at once. Units: metres,
seconds, radians; quaternions (w, x, y, z); Blender axes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...body import FOOT_L, HAND_L, HEAD, NECK, WAIST, SensorSamples
from . import quaternions as quat
from .character import Character
from .feet import FloorOptions, FootPlanter, flatten_on_floor, keep_above_floor
from .filters import OneEuroFilter, OneEuroParams
from .fingers import StrainMap, strain_to_curl
from .ik import (
    DEFAULT_SOFTNESS,
    TwoBoneSolution,
    limb_rotations,
    reference_bend_direction,
    rest_limb,
    swing_bend_direction,
    two_bone_ik,
)
from .live import LiveNaiveSolver, LiveTablesSolver
from .normalise import character_limb_frames, performer_limb_frames
from .profile import PerformerProfile
from .sensors import HoldLastValid
from .tables import CorrespondenceTables, default_tables, key_points

_DOWN = np.array([0.0, 0.0, -1.0])
_FORWARD = np.array([0.0, -1.0, 0.0])
SIDES = ("L", "R")

# Elbow and knee direction rules (body frame; left side, the right is mirrored in X).
# The singular limb direction (-reference axis) is where the limb cannot go.
ELBOW_REFERENCE_AXIS = np.array([0.5, -0.7, 0.5])  # singular: into the body, behind
ELBOW_WHEN_HANGING = np.array([0.25, 0.97, 0.0])  # back and a little out
# Elbows also sink under gravity: a constant downward pull, too weak to cancel the swing
# direction anywhere more than 30 degrees from the singular direction (checked in tests).
ELBOW_DOWN_BIAS = 0.5
KNEE_REFERENCE_AXIS = np.array([0.0, -0.3, -1.0])  # singular: the foot up behind the head
KNEE_WHEN_HANGING = np.array([0.0, -1.0, 0.0])  # forward

# Landmarks a palm can touch (the other palm is handled separately).
TOUCH_LANDMARKS = (
    "LM-face",
    "LM-chin",
    "LM-head_top",
    "LM-chest",
    "LM-shoulder.L",
    "LM-shoulder.R",
    "LM-hip.L",
    "LM-hip.R",
    "LM-knee.L",
    "LM-knee.R",
)


@dataclass(frozen=True)
class RetargetOptions:
    """Everything an animator may tune (metres, seconds, Hz)."""

    softness: float = DEFAULT_SOFTNESS
    contact_radius: float = 0.12  # performer metres: palm-to-landmark distance for refinement
    refine_contacts: bool = True
    position_filter: OneEuroParams | None = field(default_factory=OneEuroParams)
    twist_filter: OneEuroParams | None = field(
        default_factory=lambda: OneEuroParams(min_cutoff_hz=0.3, beta=2.0)
    )
    floor: FloorOptions = field(default_factory=FloorOptions)
    plant_feet: bool = True
    strain_map: StrainMap = field(default_factory=StrainMap.seed_default)


def _mirror(v: np.ndarray) -> np.ndarray:
    return np.array([-v[0], v[1], v[2]])


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


class CharacterPose:
    """The character's pose over N frames.

    ``rotations`` (N, B, 4): each bone's world (armature-space) rotation *relative to its
    rest* (w, x, y, z), so a bone's pose matrix is ``R(rotations) @ rest_matrix``;
    ``hips_position`` (N, 3): the hips bone head in armature space (metres). IK targets
    for rigs driven by constraints: ``ik_targets`` (N, 4, 3) wrist L/R, ankle L/R;
    ``ik_poles`` (N, 4, 3) pole points; ``ik_orientations`` (N, 4, 4) hand/foot deltas.
    """

    def __init__(
        self,
        character: Character,
        rotations: np.ndarray,
        hips_position: np.ndarray,
        ik_targets: np.ndarray,
        ik_poles: np.ndarray,
        planted: np.ndarray,
    ) -> None:
        self.character = character
        self.rotations = rotations
        self.hips_position = hips_position
        self.ik_targets = ik_targets
        self.ik_poles = ik_poles
        self.planted = planted
        self._heads: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.hips_position)

    def bone_heads(self) -> np.ndarray:
        """World positions (N, B, 3) of every bone head by forward kinematics."""
        if self._heads is None:
            c = self.character
            n = len(self)
            heads = np.zeros((n, len(c.bone_names), 3))
            hips = c.roles["hips"]
            for b, parent in enumerate(c.parents):
                if parent < 0 or b == hips:
                    # Bones above the hips (controls) stay at rest relative to the hips.
                    heads[:, b] = self.hips_position + (c.rest_heads[b] - c.rest_heads[hips])
                    continue
                offset = c.rest_heads[b] - c.rest_heads[parent]
                heads[:, b] = heads[:, parent] + quat.rotate(self.rotations[:, parent], offset)
            self._heads = heads
        return self._heads

    def landmarks(self, names=None) -> dict[str, np.ndarray]:
        """World landmark positions, name -> (N, 3) metres."""
        c = self.character
        heads = self.bone_heads()
        out = {}
        for i, name in enumerate(c.landmark_names):
            if names is not None and name not in names:
                continue
            b = c.landmark_bones[i]
            offset = c.landmark_rest[i] - c.rest_heads[b]
            out[name] = heads[:, b] + quat.rotate(self.rotations[:, b], offset)
        return out

    def local_rotations(self) -> np.ndarray:
        """Blender pose-bone rotations (N, B, 4) (``rotation_quaternion``, w x y z):
        ``rest^-1 * parent_delta^-1 * delta * rest`` for each bone."""
        c = self.character
        rest = c.rest_orientations
        parent_delta = np.where(
            (c.parents >= 0)[None, :, None],
            self.rotations[:, np.maximum(c.parents, 0)],
            quat.IDENTITY,
        )
        relative = quat.multiply(quat.conjugate(parent_delta), self.rotations)
        return quat.positive_w(quat.multiply(quat.multiply(quat.conjugate(rest), relative), rest))


class _PipelineBase:
    """What the table method and the naive baseline share: sensors to body segments."""

    def __init__(
        self,
        profile: PerformerProfile,
        character: Character,
        options: RetargetOptions | None = None,
    ) -> None:
        self.profile = profile
        self.character = character
        self.options = options or RetargetOptions()
        self.perf_frames = performer_limb_frames(profile)
        self.char_frames = character_limb_frames(character)
        c = character
        self._rest_limbs = {}
        for kind, (a, b, tip) in {
            "arm": ("upper_arm", "forearm", "hand"),
            "leg": ("thigh", "shin", "foot"),
        }.items():
            root = np.array([c.head(f"{a}.{s}") for s in SIDES])
            middle = np.array([c.head(f"{b}.{s}") for s in SIDES])
            end = np.array([c.head(f"{tip}.{s}") for s in SIDES])
            normal = quat.unit(np.cross(middle - root, end - middle))
            # A straight rest limb has no bend plane: assume the natural one.
            fallback = np.array([[-1.0, 0, 0], [-1.0, 0, 0]]) if kind == "arm" else None
            if fallback is None:
                fallback = np.array([[1.0, 0, 0], [1.0, 0, 0]])
            bad = np.linalg.norm(np.cross(middle - root, end - middle), axis=-1) < 1e-7
            normal[bad] = fallback[bad]
            self._rest_limbs[kind] = (root, middle, end, normal)
        self._rest_frames = {kind: rest_limb(*limb) for kind, limb in self._rest_limbs.items()}
        self._lengths = {
            "arm": (
                np.array([c.upper_arm(s) for s in SIDES]),
                np.array([c.forearm(s) for s in SIDES]),
            ),
            "leg": (np.array([c.thigh(s) for s in SIDES]), np.array([c.shank(s) for s in SIDES])),
        }
        self._palm_offsets = np.array(
            [c.landmark(f"LM-palm.{s}") - c.head(f"hand.{s}") for s in SIDES]
        )
        self._perf_palm = np.array([profile.offsets[f"palm.{s}"] for s in SIDES])
        self._hip_rest = c.head("hips")
        self._spine_offsets = {
            "spine": c.head("spine") - c.head("hips"),
            "chest": c.head("chest") - c.head("spine"),
            "neck": c.head("neck") - c.head("chest"),
            "head": c.head("head") - c.head("neck"),
        }
        self._waist_from_hips = c.waist - c.head("hips")
        self._spine_steps = np.array(
            [
                -self._waist_from_hips,
                self._spine_offsets["spine"],
                self._spine_offsets["chest"],
                self._spine_offsets["neck"],
            ]
        )
        solver_roles = {"hips", "spine", "chest", "neck", "head", "jaw"} | {
            f"{name}.{side}"
            for side in SIDES
            for name in ("shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe")
        }
        role_of_bone = {i: role for role, i in c.roles.items()}
        # Bones the solver does not set follow their parent, bent by a strain channel if
        # one drives them (fingers, jaw); in parent-first order.
        self._strain_bones = [
            (b, int(parent), role_of_bone.get(b))
            for b, parent in enumerate(c.parents)
            if parent >= 0
            and (role_of_bone.get(b) not in solver_roles or role_of_bone.get(b) == "jaw")
            and b != c.roles["hips"]
        ]
        self._prepare_strain()
        self._prepare_assembly()
        self.leg_ratio = float(self.char_frames.lengths[2:4].mean() / profile.leg_length)
        self.height_ratio = float(c.height / profile.height)
        self.reset()

    def reset(self) -> None:
        """Forget filter, hold and planting state (e.g. a new take)."""
        self._hold = HoldLastValid(
            self.profile.reference_sensor_positions(), self.profile.sensor_orientations
        )
        opts = self.options
        self._twist_filter = OneEuroFilter(opts.twist_filter) if opts.twist_filter else None
        self._point_filter = OneEuroFilter(opts.position_filter) if opts.position_filter else None
        self._planter = FootPlanter(2, opts.floor.release_s)
        self._last_ankles: np.ndarray | None = None
        self._last_time: float | None = None

    # ----------------------------------------------------------------------------------
    def _segments(self, frames: SensorSamples):
        """Segment orientations (N, 7, 4) and attention points (N, 7, 3).

        The chest is the pelvis times the filtered pelvis-to-chest twist. Points are not
        filtered here (see :meth:`_filtered`)."""
        positions, sensor_q = self._hold(frames)
        seg_q = self.profile.segment_orientations(sensor_q)
        pelvis = seg_q[:, WAIST]
        twist = quat.multiply(quat.conjugate(pelvis), seg_q[:, NECK])
        twist = quat.positive_w(twist)  # the twist stays far from a half turn
        if self._twist_filter is not None:
            twist = quat.normalise(self._twist_filter(twist, frames.times_s))
        seg_q = seg_q.copy()
        seg_q[:, NECK] = quat.multiply(pelvis, twist)
        return seg_q, self.profile.attention_points(positions, seg_q)

    _GROUNDED = (WAIST, FOOT_L, FOOT_L + 1)

    def _filtered(self, points: np.ndarray, body: np.ndarray, times: np.ndarray):
        """One Euro filtered (waist and ankles (N, 3, 3) in the studio, ``body`` (N, K, 3)).

        The points where the body meets the studio are filtered in the studio; hands and
        head are filtered as the body sees them (relative to the neck base in the chest
        frame, ``body``): a performer turning on the spot holds those still, so the filter
        adds no lag to a turn and cannot move the hands about the chest."""
        grounded = points[:, self._GROUNDED]
        if self._point_filter is None:
            return grounded, body
        both = self._point_filter(np.concatenate((grounded, body), axis=1), times)
        return both[:, :3], both[:, 3:]

    SPINE_ROLES = ("hips", "spine", "chest", "neck", "head")

    def _spine(self, seg_q: np.ndarray, waist: np.ndarray):
        """Character spine rotations and joint positions from pelvis/chest/head.

        Returns the rotations (N, 5, 4) in :attr:`SPINE_ROLES` order, the same as a dict
        of views (role -> (N, 4); writing the array updates it), the hips head and the
        neck base (N, 3) metres. Spine and neck are halfway (slerp) between their ends;
        both halfway turns, and the four joint offsets, are one numpy call each (a live
        frame pays per call)."""
        n = len(seg_q)
        spine_q = np.empty((n, 5, 4))
        spine_q[:, 0::2] = seg_q[:, WAIST : HEAD + 1]  # pelvis, chest, head (sensor order)
        spine_q[:, 1::2] = quat.slerp(seg_q[:, WAIST:HEAD], seg_q[:, NECK : HEAD + 1], 0.5)
        d = {role: spine_q[:, i] for i, role in enumerate(self.SPINE_ROLES)}
        # waist -> hips head (by the pelvis), -> spine (hips), -> chest (spine), -> neck.
        steps = quat.rotate(spine_q[:, self._SPINE_STEP_BONES], self._spine_steps)
        hips = waist + steps[:, 0]
        neck = hips + steps[:, 1] + steps[:, 2] + steps[:, 3]
        return spine_q, d, hips, neck

    _SPINE_STEP_BONES = np.array([0, 0, 1, 2])  # the spine bones that turn each step

    def _performer_legs(self, seg_q, points):
        """Performer hip, knee and ankle (N, 2, 3) and thigh orientations (N, 2, 4)."""
        p = self.profile
        hips = points[:, WAIST, None] + quat.rotate(
            seg_q[:, WAIST, None], np.array([p.offsets["hip.L"], p.offsets["hip.R"]])
        )
        ankles = points[:, FOOT_L : FOOT_L + 2]
        forward = quat.rotate(seg_q[:, FOOT_L : FOOT_L + 2], _FORWARD)
        sol = two_bone_ik(
            hips, ankles, p.segments["thigh"], p.segments["shank"], forward, softness=0.0
        )
        front = quat.unit(quat.cross(sol.middle - hips, sol.normal))
        # The thigh's reference frame: along -Z, front -Y (as the profile's landmarks are).
        thigh_q = quat.frame_rotation(_DOWN, _FORWARD, quat.unit(sol.middle - hips), front)
        return sol, thigh_q

    def _performer_arms(self, seg_q, points):
        p = self.profile
        shoulders = points[:, NECK, None] + quat.rotate(
            seg_q[:, NECK, None], np.array([p.offsets["shoulder.L"], p.offsets["shoulder.R"]])
        )
        wrists = points[:, HAND_L : HAND_L + 2]
        bend = self._elbow_directions(seg_q[:, NECK], wrists - shoulders)
        return two_bone_ik(
            shoulders, wrists, p.segments["upper_arm"], p.segments["forearm"], bend, softness=0.0
        )

    _MIRROR = np.array([[1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]])  # left, right: mirror in X
    _ELBOW_BEND = reference_bend_direction(ELBOW_REFERENCE_AXIS, ELBOW_WHEN_HANGING)
    _KNEE_BEND = reference_bend_direction(KNEE_REFERENCE_AXIS, KNEE_WHEN_HANGING)

    def _elbow_directions(self, chest_q: np.ndarray, shoulder_to_wrist: np.ndarray) -> np.ndarray:
        local = quat.rotate_inverse(chest_q[:, None], shoulder_to_wrist) * self._MIRROR
        out = swing_bend_direction(
            local, ELBOW_REFERENCE_AXIS, ELBOW_WHEN_HANGING, self._ELBOW_BEND
        )
        out = out * self._MIRROR
        out[..., 2] -= ELBOW_DOWN_BIAS
        return quat.rotate(chest_q[:, None], out)

    def _knee_directions(self, pelvis_q, hip_to_ankle, foot_q):
        local = quat.rotate_inverse(pelvis_q[:, None], hip_to_ankle)
        swing = swing_bend_direction(local, KNEE_REFERENCE_AXIS, KNEE_WHEN_HANGING, self._KNEE_BEND)
        # Knees over the feet: lean the knee towards where the toes point.
        toes = quat.rotate_inverse(pelvis_q[:, None], quat.rotate(foot_q, _FORWARD))
        return quat.rotate(pelvis_q[:, None], swing + toes)

    def _prepare_strain(self) -> None:
        """Batch the strain-driven bones by depth below the solver's bones, and the map
        from curl channels to signed bend angles, so a frame takes a few array calls."""
        c = self.character
        depth = {}
        for b, parent, _role in self._strain_bones:
            depth[b] = depth.get(parent, 0) + 1
        # Columns in depth order, so that each level is a contiguous slice of them.
        bones = sorted(self._strain_bones, key=lambda bone: depth[bone[0]])
        column = {b: k for k, (b, _parent, _role) in enumerate(bones)}
        self._strain_levels = []
        for level in sorted(set(depth.values())):
            members = [k for k, (b, _p, _r) in enumerate(bones) if depth[b] == level]
            self._strain_levels.append(
                (
                    np.array([bones[k][0] for k in members]),
                    np.array([bones[k][1] for k in members]),
                    slice(members[0], members[-1] + 1),
                )
            )
        channels = len(self.profile.strain_open)
        angles = np.zeros((channels, len(bones)))
        strain_map = self.options.strain_map
        for channel, bends in strain_map.bends.items():
            for role, full in bends:
                if channel < channels and role in c.roles and c.roles[role] in column:
                    angles[channel, column[c.roles[role]]] = full * self._bend_sign(role)
        self._curl_to_angle = angles
        # A bend about a bone's local X axis is a turn about that axis in armature space.
        rest = c.rest_orientations[[b for b, _p, _r in bones]]
        self._strain_axes = quat.rotate(rest, np.array([1.0, 0.0, 0.0]))

    def _fingers(self, frames: SensorSamples, rotations: np.ndarray) -> None:
        """Finger and jaw rotations in place, from the strain channels."""
        p = self.profile
        channels = min(frames.strain.shape[1], len(p.strain_open))
        curl = strain_to_curl(
            frames.strain[:, :channels], p.strain_open[:channels], p.strain_closed[:channels]
        )
        angles = curl @ self._curl_to_angle[:channels]
        world_local = quat.from_axis_angle(self._strain_axes, angles)
        for bones, parents, columns in self._strain_levels:
            rotations[:, bones] = quat.multiply(rotations[:, parents], world_local[:, columns])

    def _bend_sign(self, role: str) -> float:
        """+1 or -1: the sense of a positive bend that closes a finger or opens the jaw."""
        cache = self.__dict__.setdefault("_bend_signs", {})
        if role not in cache:
            c = self.character
            b = c.roles[role]
            rest = c.rest_orientations[b]
            vector = c.rest_tails[b] - c.rest_heads[b]
            turned = quat.rotate(
                quat.multiply(
                    quat.multiply(rest, quat.from_axis_angle(np.array([1.0, 0, 0]), 0.3)),
                    quat.conjugate(rest),
                ),
                vector,
            )
            move = turned - vector
            if role == "jaw":
                sign = 1.0 if move[2] < 0 else -1.0  # the chin goes down
            else:
                side = role[-1]
                palm = c.landmark(f"LM-palm.{side}") - c.head(f"hand.{side}")
                hand_axis = quat.unit(
                    c.rest_tails[c.roles[f"hand.{side}"]] - c.head(f"hand.{side}")
                )
                palm_side = quat.unit(palm - np.dot(palm, hand_axis) * hand_axis)
                sign = 1.0 if np.dot(move, palm_side) > 0 else -1.0
            cache[role] = sign
        return cache[role]

    def _prepare_assembly(self) -> None:
        """Which solved rotation each solver bone takes, as two index arrays, so that
        :meth:`_assemble` is one gather and one scatter. Source columns: the spine
        (:attr:`SPINE_ROLES`), then upper arm, forearm, hand, thigh, shin, foot (L, R)."""
        r = self.character.roles
        column = {role: i for i, role in enumerate(self.SPINE_ROLES)}
        for k, name in enumerate(("upper_arm", "forearm", "hand", "thigh", "shin", "foot")):
            for i, s in enumerate(SIDES):
                column[f"{name}.{s}"] = 5 + 2 * k + i
        # Shoulders turn with the chest, toes with their foot, the jaw with the head (the
        # strain channels bend the jaw afterwards).
        follows = {f"shoulder.{s}": "chest" for s in SIDES}
        follows.update({f"toe.{s}": f"foot.{s}" for s in SIDES})
        follows["jaw"] = "head"
        bones, sources = [], []
        for role in (*column, *follows):
            if role in r:
                bones.append(r[role])
                sources.append(column[follows.get(role, role)])
        self._assembly_bones = np.array(bones)
        self._assembly_sources = np.array(sources)

    def _assemble(self, n, spine_q, arm_rot, leg_rot, hand_q, foot_q):
        """World delta rotations (N, B, 4) of every bone: the solver's, identity elsewhere."""
        c = self.character
        solved = np.concatenate(
            (spine_q, arm_rot[0], arm_rot[1], hand_q, leg_rot[0], leg_rot[1], foot_q), axis=1
        )
        rotations = np.empty((n, len(c.bone_names), 4))
        rotations[:] = quat.IDENTITY
        rotations[:, self._assembly_bones] = solved[:, self._assembly_sources]
        return rotations

    @staticmethod
    def _poles(solution) -> np.ndarray:
        """Pole points for constraint-driven rigs: out from the middle joint, in the plane."""
        reach = solution.end - solution.root
        length = np.sqrt(np.add.reduce(reach * reach, -1, keepdims=True))
        axis = reach / np.maximum(length, 1e-12)  # quat.unit, sharing the length
        offset = solution.middle - solution.root
        perpendicular = offset - np.add.reduce(offset * axis, -1, keepdims=True) * axis
        return solution.middle + quat.unit(perpendicular) * (length + 0.1)


class Retargeter(_PipelineBase):
    """The correspondence-table retargeter (see the module docstring)."""

    def __init__(
        self,
        profile: PerformerProfile,
        character: Character,
        tables: CorrespondenceTables | None = None,
        options: RetargetOptions | None = None,
    ) -> None:
        super().__init__(profile, character, options)
        self.tables = tables if tables is not None else default_tables_for(profile, character)
        c = character
        self._prepare_touches()
        self._foot_points = np.array([c.foot_points(s) for s in SIDES])
        self._ankle_height = c.ankle_height
        self._live = LiveTablesSolver(self)

    def performer_values(self, samples) -> np.ndarray:
        """The performer's normalised extremity values (N, 5, 3) for these samples
        (unfiltered; filter and planting state untouched): what a table row captured
        from the live performer takes as its performer value."""
        frames = SensorSamples.coerce(samples)
        hold = HoldLastValid(
            self.profile.reference_sensor_positions(), self.profile.sensor_orientations
        )
        positions, sensor_q = hold(frames)
        seg_q = self.profile.segment_orientations(sensor_q)
        points = self.profile.attention_points(positions, seg_q)
        chest, pelvis = seg_q[:, NECK], seg_q[:, WAIST]
        palms = points[:, HAND_L : HAND_L + 2] + quat.rotate(
            seg_q[:, HAND_L : HAND_L + 2], self._perf_palm
        )
        relative = np.empty((len(frames), 5, 3))
        relative[:, 0:2] = quat.rotate_inverse(chest[:, None], palms - points[:, NECK, None])
        relative[:, 2:4] = quat.rotate_inverse(
            pelvis[:, None], points[:, FOOT_L : FOOT_L + 2] - points[:, WAIST, None]
        )
        relative[:, 4] = quat.rotate_inverse(chest, points[:, HEAD] - points[:, NECK])
        return self.perf_frames.normalise(relative)

    def character_values(self, landmark: str) -> np.ndarray:
        """The character's normalised values (5, 3) of one of its landmarks at rest (for
        every extremity: relative to the neck base for hands and head, to the waist for
        feet): what a captured row takes as its character value."""
        c = self.character
        point = c.landmark(landmark)
        relative = np.empty((5, 3))
        relative[0:2] = point - c.neck_base
        relative[2:4] = point - c.waist
        relative[4] = point - c.neck_base
        return self.char_frames.normalise(relative)

    def capture_row(self, samples, table: str, landmark: str, name: str | None = None):
        """Tables with a row captured from the performer's last sample: the performer's
        current value on ``table`` paired with the character's ``landmark`` (one click in
        the UI). The solver uses the new tables from the next frame on."""
        from .normalise import AXES, EXTREMITIES
        from .tables import Row

        extremity, _, axis = table.rpartition(".")
        e, a = EXTREMITIES.index(extremity), AXES.index(axis)
        performer = float(self.performer_values(samples)[-1, e, a])
        character = float(self.character_values(landmark)[e, a])
        self.tables = self.tables.with_row(table, Row(name or landmark, performer, character))
        return self.tables

    def solve(self, samples) -> CharacterPose:
        """The character's pose for N frames of sensor samples (see :class:`CharacterPose`)."""
        frames = SensorSamples.coerce(samples)
        n = len(frames)
        if n == 1:
            # One live frame: the same pipeline on Python floats (numpy's per-call cost
            # would be nearly all of the time on arrays this small); see .live.
            return self._live.solve(frames)
        p = self.profile
        opts = self.options
        seg_q, points = self._segments(frames)
        pelvis, chest = seg_q[:, WAIST], seg_q[:, NECK]
        hand_q = seg_q[:, HAND_L : HAND_L + 2]
        foot_q = seg_q[:, FOOT_L : FOOT_L + 2]
        neck = points[:, NECK]
        palms = points[:, HAND_L : HAND_L + 2] + quat.rotate(hand_q, self._perf_palm)
        body = quat.rotate_inverse(
            chest[:, None], np.concatenate((palms, points[:, HEAD, None]), axis=1) - neck[:, None]
        )
        grounded, body = self._filtered(points, body, frames.times_s)
        points = points.copy()
        points[:, self._GROUNDED] = grounded
        waist, ankles = grounded[:, 0], grounded[:, 1:]

        # Tables: normalise on the performer, map, denormalise on the character.
        relative = np.empty((n, 5, 3))
        relative[:, 0:2] = body[:, 0:2]
        relative[:, 2:4] = quat.rotate_inverse(pelvis[:, None], ankles - waist[:, None])
        relative[:, 4] = body[:, 2]
        mapped = self.char_frames.denormalise(
            self.tables.evaluate(self.perf_frames.normalise(relative))
        )

        # Root and spine.
        char_waist = np.empty_like(waist)
        char_waist[:, :2] = waist[:, :2] * self.leg_ratio
        char_waist[:, 2] = waist[:, 2] * (self.character.waist[2] / p.waist_height)
        spine_q, d_spine, hips, char_neck = self._spine(seg_q, char_waist)
        head_target = quat.rotate(chest, mapped[:, 4])
        head_now = quat.rotate(d_spine["neck"], self._spine_offsets["head"])
        spine_q[:, 3] = quat.multiply(quat.from_two_vectors(head_now, head_target), d_spine["neck"])

        # Legs and floor.
        ankle_targets = char_waist[:, None] + quat.rotate(pelvis[:, None], mapped[:, 2:4])
        lift = ankles[..., 2] - p.segments["ankle_height"]
        char_lift = lift * self.leg_ratio
        floor_weight = 1.0 - _smoothstep(
            (char_lift - 0.5 * opts.floor.floor_band) / opts.floor.floor_band
        )
        floor_z = self._ankle_height + np.maximum(char_lift, 0.0)
        ankle_targets[..., 2] += floor_weight * (floor_z - ankle_targets[..., 2])
        foot_q = flatten_on_floor(foot_q, char_lift, opts.floor.flat_band)
        planted = self._planted(ankles, lift, frames.times_s)
        if opts.plant_feet:
            ankle_targets[..., :2] = self._planter(ankle_targets[..., :2], planted, frames.times_s)
            ankle_targets[..., 2] = np.where(planted, self._ankle_height, ankle_targets[..., 2])
        ankle_targets = keep_above_floor(ankle_targets, foot_q, self._foot_points)
        hip_joints = hips[:, None] + quat.rotate(
            pelvis[:, None], self._rest_limbs["leg"][0] - self._hip_rest
        )
        knee_dir = self._knee_directions(pelvis, ankle_targets - hip_joints, foot_q)
        legs = two_bone_ik(
            hip_joints, ankle_targets, *self._lengths["leg"], knee_dir, opts.softness
        )
        leg_rot = limb_rotations(legs, self._rest_frames["leg"])

        # Hands: table targets, then contact refinement against both bodies' landmarks.
        palm_targets = char_neck[:, None] + quat.rotate(chest[:, None], mapped[:, 0:2])
        if opts.refine_contacts:
            palm_targets = self._refine_contacts(
                palm_targets, palms, seg_q, points, d_spine, hips, char_neck, legs, leg_rot
            )
        wrist_targets = palm_targets - quat.rotate(hand_q, self._palm_offsets)
        shoulders = char_neck[:, None] + quat.rotate(
            chest[:, None], self._rest_limbs["arm"][0] - self.character.neck_base
        )
        elbow_dir = self._elbow_directions(chest, wrist_targets - shoulders)
        arms = two_bone_ik(
            shoulders, wrist_targets, *self._lengths["arm"], elbow_dir, opts.softness
        )
        arm_rot = limb_rotations(arms, self._rest_frames["arm"])

        rotations = self._assemble(n, spine_q, arm_rot, leg_rot, hand_q, foot_q)
        self._fingers(frames, rotations)
        limbs = TwoBoneSolution(  # arms then legs, for one pole computation
            *(
                np.concatenate((a, b), axis=1)
                for a, b in (
                    (arms.root, legs.root),
                    (arms.middle, legs.middle),
                    (arms.end, legs.end),
                )
            ),
            None,
            None,
        )
        targets, poles = limbs.end, self._poles(limbs)
        return CharacterPose(self.character, rotations, hips, targets, poles, planted)

    def _planted(self, ankles: np.ndarray, lift: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Performer feet on the floor (N, 2): low and slow (speed from the last frame)."""
        fl = self.options.floor
        previous = ankles[:-1]
        prev_t = times[:-1]
        if self._last_ankles is not None:
            previous = np.concatenate((self._last_ankles[None], previous))
            prev_t = np.concatenate(([self._last_time], prev_t))
        else:
            previous = np.concatenate((ankles[:1], previous))
            prev_t = np.concatenate((times[:1] - 1.0, prev_t))
        dt = np.maximum(times - prev_t, 1e-6)
        speed = np.linalg.norm(ankles[..., :2] - previous[..., :2], axis=-1) / dt[:, None]
        self._last_ankles = ankles[-1].copy()
        self._last_time = float(times[-1])
        return (lift < fl.contact_height) & (speed < fl.contact_speed)

    _PERF_SEGMENTS = ("pelvis", "chest", "head", "thigh.L", "thigh.R")
    _CHAR_SLOTS = ("hips", "chest", "head", "thigh.L", "thigh.R", "shoulder.L", "shoulder.R", "jaw")

    def _prepare_touches(self) -> None:
        """Index arrays for the landmarks a palm can touch, on both bodies."""
        p, c = self.profile, self.character
        slot_of_bone = {
            c.roles[role]: i for i, role in enumerate(self._CHAR_SLOTS) if role in c.roles
        }
        perf_seg, perf_off, char_slot, char_off = [], [], [], []
        for name in TOUCH_LANDMARKS:
            if name not in p.landmarks or not c.has_landmark(name):
                continue
            segment, offset = p.landmarks[name]
            li = c.landmark_names.index(name)
            bone = int(c.landmark_bones[li])
            if segment not in self._PERF_SEGMENTS or bone not in slot_of_bone:
                continue
            perf_seg.append(self._PERF_SEGMENTS.index(segment))
            perf_off.append(offset)
            char_slot.append(slot_of_bone[bone])
            char_off.append(c.landmark_rest[li] - c.rest_heads[bone])
        self._touch_perf_seg = np.array(perf_seg, dtype=int)
        self._touch_perf_off = np.array(perf_off).reshape(-1, 3)
        self._touch_char_slot = np.array(char_slot, dtype=int)
        self._touch_char_off = np.array(char_off).reshape(-1, 3)
        r = c.roles
        chest = c.head("chest")
        # Heads of the shoulder bones (from the chest head) and of the jaw (from the head).
        self._shoulder_offsets = np.array(
            [
                c.rest_heads[r[f"shoulder.{s}"]] - chest if f"shoulder.{s}" in r else np.zeros(3)
                for s in SIDES
            ]
        )
        self._jaw_offset = c.rest_heads[r["jaw"]] - c.head("head") if "jaw" in r else np.zeros(3)

    def _refine_contacts(
        self, targets, palms, seg_q, points, d_spine, hips, char_neck, legs, leg_rot
    ):
        """Draw each palm target towards the character's landmark the performer touches."""
        if len(self._touch_perf_seg) == 0:
            return targets
        radius = self.options.contact_radius
        scale = self.height_ratio
        n = len(targets)
        # The performer's landmarks, from its segments.
        perf_legs, perf_thigh = self._performer_legs(seg_q, points)
        perf_origin = np.empty((n, 5, 3))
        perf_q = np.empty((n, 5, 4))
        perf_origin[:, :3] = points[:, [WAIST, NECK, HEAD]]
        perf_q[:, :3] = seg_q[:, [WAIST, NECK, HEAD]]
        perf_origin[:, 3:] = perf_legs.root
        perf_q[:, 3:] = perf_thigh
        seg = self._touch_perf_seg
        perf_lm = perf_origin[:, seg] + quat.rotate(perf_q[:, seg], self._touch_perf_off)
        # The character's landmarks, from the bones solved so far.
        chest_q, head_q = d_spine["chest"], d_spine["head"]
        chest_head = char_neck - quat.rotate(chest_q, self._spine_offsets["neck"])
        head_head = char_neck + quat.rotate(d_spine["neck"], self._spine_offsets["head"])
        slot_origin = np.empty((n, 8, 3))
        slot_q = np.empty((n, 8, 4))
        slot_origin[:, 0], slot_q[:, 0] = hips, d_spine["hips"]
        slot_origin[:, 1], slot_q[:, 1] = chest_head, chest_q
        slot_origin[:, 2], slot_q[:, 2] = head_head, head_q
        slot_origin[:, 3:5], slot_q[:, 3:5] = legs.root, leg_rot[0]
        slot_origin[:, 5:7] = chest_head[:, None] + quat.rotate(
            chest_q[:, None], self._shoulder_offsets
        )
        slot_q[:, 5:7] = chest_q[:, None]
        slot_origin[:, 7] = head_head + quat.rotate(head_q, self._jaw_offset)
        slot_q[:, 7] = head_q
        slot = self._touch_char_slot
        char_lm = slot_origin[:, slot] + quat.rotate(slot_q[:, slot], self._touch_char_off)
        gap = palms[:, None] - perf_lm[:, :, None]  # (N, K, 2, 3)
        distance = np.sqrt(np.sum(gap * gap, axis=-1))  # (N, K, 2)
        wanted = char_lm[:, :, None] + gap * scale
        # Strength from the nearest landmark; shares by inverse square distance, so the
        # touched landmark alone decides at contact (no pull from its neighbours).
        strength = _smoothstep(1.0 - distance.min(axis=1) / radius)
        share = _smoothstep(1.0 - distance / radius) / (distance * distance + 1e-8)
        share = share / np.maximum(share.sum(axis=1, keepdims=True), 1e-12)
        goal = np.sum(share[..., None] * wanted, axis=1)
        targets = targets + strength[..., None] * (goal - targets)
        # Palm to palm: both move symmetrically about their midpoint.
        gap = palms[:, 0] - palms[:, 1]
        weight = _smoothstep(1.0 - np.linalg.norm(gap, axis=-1) / radius)[:, None]
        middle = 0.5 * (targets[:, 0] + targets[:, 1])
        wanted_l = middle + 0.5 * gap * scale
        wanted_r = middle - 0.5 * gap * scale
        targets = targets.copy()
        targets[:, 0] += weight * (wanted_l - targets[:, 0])
        targets[:, 1] += weight * (wanted_r - targets[:, 1])
        return targets


class NaiveRetargeter(_PipelineBase):
    """The baseline: the performer's own joint angles copied, root scaled by height."""

    def __init__(
        self,
        profile: PerformerProfile,
        character: Character,
        options: RetargetOptions | None = None,
    ) -> None:
        super().__init__(profile, character, options)
        p = profile
        # The performer's reference limbs hang straight; give them the character's rest
        # bend planes so that "rest" on one body means "rest" on the other.
        self._perf_rest = {}
        for kind, (upper, lower), roots in (
            ("arm", (p.segments["upper_arm"], p.segments["forearm"]), ("shoulder.L", "shoulder.R")),
            ("leg", (p.segments["thigh"], p.segments["shank"]), ("hip.L", "hip.R")),
        ):
            root = np.array([p.offsets[k] for k in roots])
            middle = root + upper * _DOWN
            end = middle + lower * _DOWN
            self._perf_rest[kind] = rest_limb(root, middle, end, self._rest_limbs[kind][3])
        self._live = LiveNaiveSolver(self)

    def reset(self) -> None:
        """As the table solver, but the chest turns as its sensor says (the paper's
        starting point: waist and neck rotations used as measured, section 2.4)."""
        super().reset()
        self._twist_filter = None

    def solve(self, samples) -> CharacterPose:
        """The character's pose for N frames (same output as :meth:`Retargeter.solve`)."""
        frames = SensorSamples.coerce(samples)
        n = len(frames)
        if n == 1:
            return self._live.solve(frames)  # on Python floats, see .live
        seg_q, points = self._segments(frames)
        chest = seg_q[:, NECK]
        hand_q = seg_q[:, HAND_L : HAND_L + 2]
        foot_q = seg_q[:, FOOT_L : FOOT_L + 2]
        wrists = quat.rotate_inverse(
            chest[:, None], points[:, HAND_L : HAND_L + 2] - points[:, NECK, None]
        )
        grounded, wrists = self._filtered(points, wrists, frames.times_s)
        points = points.copy()
        points[:, self._GROUNDED] = grounded
        points[:, HAND_L : HAND_L + 2] = points[:, NECK, None] + quat.rotate(chest[:, None], wrists)
        perf_arms = self._performer_arms(seg_q, points)
        perf_legs, _ = self._performer_legs(seg_q, points)
        arm_rot = limb_rotations(perf_arms, self._perf_rest["arm"])
        leg_rot = limb_rotations(perf_legs, self._perf_rest["leg"])
        char_waist = points[:, WAIST] * self.height_ratio
        spine_q, _d_spine, hips, _neck = self._spine(seg_q, char_waist)
        rotations = self._assemble(n, spine_q, arm_rot, leg_rot, hand_q, foot_q)
        self._fingers(frames, rotations)
        pose = CharacterPose(
            self.character,
            rotations,
            hips,
            np.zeros((n, 4, 3)),
            np.zeros((n, 4, 3)),
            np.zeros((n, 2), bool),
        )
        # Targets and poles where the copied angles put the limbs (forward kinematics).
        heads = pose.bone_heads()
        r = self.character.roles
        limbs = [("upper_arm", "forearm", "hand"), ("thigh", "shin", "foot")]
        order = [(a, b, c, s) for a, b, c in limbs for s in SIDES]
        chain = np.array([[r[f"{a}.{s}"], r[f"{b}.{s}"], r[f"{c}.{s}"]] for a, b, c, s in order])
        solved = TwoBoneSolution(
            heads[:, chain[:, 0]], heads[:, chain[:, 1]], heads[:, chain[:, 2]], None, None
        )
        pose.ik_targets = solved.end
        pose.ik_poles = self._poles(solved)
        return pose


def default_tables_for(profile: PerformerProfile, character: Character) -> CorrespondenceTables:
    """Default correspondence tables from a performer's calibration and the character's
    landmarks (key poses and landmark rows, see :func:`.tables.default_tables`)."""
    perf_frames = performer_limb_frames(profile)
    char_frames = character_limb_frames(character)
    perf_lm = {}
    neck_to_waist = np.array([0.0, 0.0, profile.waist_height - profile.neck_base_height])
    segment_origin = {
        "chest": np.zeros(3),
        "head": profile.offsets["head"],
        "pelvis": neck_to_waist,
    }
    for side in SIDES:
        hip = neck_to_waist + profile.offsets[f"hip.{side}"]
        segment_origin[f"thigh.{side}"] = hip
        segment_origin[f"shin.{side}"] = hip - [0, 0, profile.segments["thigh"]]
        wrist = profile.offsets[f"shoulder.{side}"] - [0, 0, profile.arm_length]
        segment_origin[f"hand.{side}"] = wrist
        segment_origin[f"foot.{side}"] = hip - [0, 0, profile.leg_length]
    for name, (seg, offset) in profile.landmarks.items():
        perf_lm[name] = segment_origin[seg] + offset
    char_lm = {
        name: character.landmark(name) - character.neck_base for name in character.landmark_names
    }
    c = character
    perf_points = key_points(
        perf_frames,
        np.array([profile.offsets[f"palm.{s}"] for s in SIDES]),
        perf_lm,
        (profile.segments["thigh"], profile.segments["shank"]),
    )
    char_points = key_points(
        char_frames,
        np.array([c.landmark(f"LM-palm.{s}") - c.head(f"hand.{s}") for s in SIDES]),
        char_lm,
        (c.thigh("L"), c.shank("L")),
    )
    return default_tables(perf_points, char_points, perf_frames, char_frames)
