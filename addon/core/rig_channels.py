"""From the solver's pose to a rig's pose-bone channels: one plan, a batch and a live path.

The bake converts a whole take at once, the live tick one frame; both must give the same
channels, so that a baked action plays back what was shown live. A :class:`ChannelPlan`
is built once per (character, rig, target) from plain arrays (no bpy: the Blender adapter
reads them off the armature) and holds everything both paths need:

- :func:`channels` (N frames, numpy: :func:`armature_space_pose` then
  :func:`.pose_space.local_channels`), the reference;
- :func:`channels_one` (one frame on Python floats, for the live tick: numpy's per-call
  cost would be most of the time on arrays this small). ``tests/addon/core/
  test_rig_channels.py`` holds the two equal.

Rig conventions (Lucy's, see ``rigs/``): deform bones take the core's rotations and
positions; ``torso`` moves rigidly with the hips; the IK controls ``hand_ik.*`` and
``foot_ik.*`` sit at the wrists and ankles with the hands' and feet's orientation; the
poles lie in each limb's bend plane; everything else stays at rest. Other rigs are
driven through their own controls (:mod:`.rig_controls`: Rigify's, a rig's own IK
constraints'): each control moves rigidly with the bone it stands for (its rest offset
from that bone kept, armature space), a pole lies in the bend plane, a still control is
keyed at rest; a control whose rig parent neither moves with a keyed bone by the
hierarchy nor stays at rest (a constraint-driven ``MCH-`` parent) is given the keyed bone
that parent was measured to move rigidly with (``parent_follow``, found by the Blender
adapter). A bone taking the core's pose whose rig parent is not the bone it hangs from in
the character (:func:`.character.kinematic_parents`: an IK rig's foot on its root) is
keyed with location too: the solved head, in its rig parent's space. Quaternions (w, x,
y, z); metres; armature space.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ...common import rotation_arrays as quat
from ...common import rotation_floats as rot
from .character import Character
from .methods import DriveTarget, choices
from .pose_space import QuaternionContinuity, local_channels
from .rig_controls import DEFORM, LUCY, ControlSet, lucy_controls, resolve_target
from .solver.plan import ForwardStep, Quaternion, Vector
from .solver.pose import CharacterPose

LIMB_CHAINS = {  # IK control -> (upper, lower, end bone), in CharacterPose.ik_poles order
    "hand_ik.L": ("upper_arm.L", "forearm.L", "hand.L"),
    "hand_ik.R": ("upper_arm.R", "forearm.R", "hand.R"),
    "foot_ik.L": ("thigh.L", "shin.L", "foot.L"),
    "foot_ik.R": ("thigh.R", "shin.R", "foot.R"),
}
POLES = {
    "hand_ik.L": "elbow_pole.L",
    "hand_ik.R": "elbow_pole.R",
    "foot_ik.L": "knee_pole.L",
    "foot_ik.R": "knee_pole.R",
}
IK_CONTROLS = (*LIMB_CHAINS, *POLES.values(), "torso")
"""What a rig needs for the ``ik`` target."""


class ChannelPlanError(ValueError):
    """A rig that cannot take the asked target; the message names what is missing."""


def keyed_bones(
    names: tuple[str, ...],
    deform: set[str],
    target: DriveTarget | str,
    hips: str = "hips",
    above_hips=(),
) -> tuple[list[str], list[str]]:
    """(bones keyed with rotation, bones keyed with location) for ``target``.

    The root, torso, the bone playing the hips and the bones it hangs from
    (``above_hips``, top first) are always keyed (at rest where the target does not move
    them), so the action plays back the same whatever the rig's pose was before; the core
    carries the bones above the hips along with the hips' position, so they need location
    keys whatever they are called. ``deform``: the bones the core moves."""
    base = list(dict.fromkeys(n for n in ("root", "torso", *above_hips, hips) if n in names))
    if DriveTarget(target) is DriveTarget.FK:
        rotated = base + [n for n in names if n in deform and n not in base]
        return rotated, base
    # IK: the limbs' upper and lower bones are solved by Blender's IK constraints and the
    # hands and feet copy their controls' rotation, so those bones are not keyed.
    solved_by_ik = {bone for chain in LIMB_CHAINS.values() for bone in chain}
    controls = [n for n in LIMB_CHAINS if n in names]
    rotated = (
        base
        + [n for n in names if n in deform and n not in solved_by_ik and n not in base]
        + controls
    )
    located = base + controls + [p for p in POLES.values() if p in names]
    return rotated, located


class FrameFloats(NamedTuple):
    """A non-identity :class:`~.character_frame.CharacterFrame` on floats: character
    space = rotation * armature space * scale + offset."""

    rotation: Quaternion
    scale: float
    offset: Vector
    """Metres, character space."""


class LocatedFloats(NamedTuple):
    """A rig bone keyed with location, in the plan's ``located`` order."""

    bone: int
    parent: int
    """The rig parent, or -1."""
    offset: Vector | None
    """Metres, armature space at rest: the parent's head to this bone's head (None
    without a parent)."""


class TorsoFloats(NamedTuple):
    """:attr:`ChannelPlan.torso` on floats."""

    bone: int
    """The rig's torso bone."""
    hips: int
    """The character's hips bone."""
    offset: Vector
    """Metres, armature space at rest: the hips' head to the torso's head."""


@dataclass(frozen=True, slots=True)
class LiveChannelPlan:
    """The float copies :func:`channels_one` reads (per rig bone B, in pose-bone order,
    unless said; quaternions (w, x, y, z), metres, armature space)."""

    frame: FrameFloats | None
    """The character's frame, or None where it is the identity (nothing to map)."""
    turns: tuple[Quaternion, ...] | None
    """:attr:`ChannelPlan.turns` (per character bone), or None."""
    rest_rotations: tuple[Quaternion, ...]
    rest_heads: tuple[Vector, ...]
    inverse_rest: tuple[Quaternion, ...]
    """The conjugates of :attr:`rest_rotations`."""
    parents: tuple[int, ...]
    char_fk: tuple[ForwardStep, ...]
    """The character's forward kinematics, parent first, for only the heads the
    conversion reads (as :func:`channels` does): on Lucy's IK target a handful of bones
    instead of all 62, every live frame."""
    located: tuple[LocatedFloats, ...]
    torso: TorsoFloats | None
    followers: tuple[tuple[int, int, Vector], ...] = ()
    """:attr:`ChannelPlan.followers` on floats."""
    derived: tuple[tuple[int, int, Vector], ...] = ()
    """:attr:`ChannelPlan.derived` on floats."""


@dataclass(frozen=True)
class ChannelPlan:
    """Everything both conversion paths need (see the module docstring).

    ``names`` (B,) rig bones in pose-bone order; ``rest_rotations`` (B, 4) and
    ``rest_heads`` (B, 3) their rest (``Bone.matrix_local``); ``parents`` (B,) index or
    -1; ``rotated`` / ``located`` the bones keyed with rotation / location (indices);
    ``copied`` (rig bone, character bone) pairs that take the core's pose as is;
    ``torso`` (rig bone, character hips, rest offset hips -> torso) or None;
    ``controls`` (limb, control rig bone, character end bone, pole rig bone or -1).
    ``turns`` (B_character, 4) or None: each character bone's turn from the rig's own rest
    to the reference pose the character was solved in (:mod:`.reference_pose`); the
    character's ``frame`` maps its space back to the armature's (:mod:`.character_frame`).
    ``live``: the :class:`LiveChannelPlan`, the float copies :func:`channels_one` reads.

    A rig driven through its own controls (:mod:`.rig_controls`) adds: ``followers``
    (rig control, character bone, rest offset (3,) from that bone's head to the control's,
    armature space): the control moves rigidly with the bone; ``poles`` (limb, rig pole):
    in the limb's bend plane; ``derived`` (rig bone, source rig bone or -1, rest offset):
    a parent moving rigidly with an earlier computed bone (-1: at rest), in order;
    ``still``: bones keyed at rest (positions in ``rotated``); ``unresolved``: rig parents
    of keyed bones whose motion is not known yet (for the adapter to measure);
    ``controls``: the :class:`.rig_controls.ControlSet`; ``target`` the resolved target.
    """

    character: Character
    names: tuple[str, ...]
    rest_rotations: np.ndarray
    rest_heads: np.ndarray
    parents: np.ndarray
    rotated: tuple[int, ...]
    located: tuple[int, ...]
    copied: tuple[tuple[int, int], ...]
    torso: tuple[int, int, np.ndarray] | None
    controls: tuple[tuple[int, int, int, int], ...]
    turns: np.ndarray | None
    live: LiveChannelPlan
    followers: tuple[tuple[int, int, np.ndarray], ...] = ()
    poles: tuple[tuple[int, int], ...] = ()
    derived: tuple[tuple[int, int, np.ndarray], ...] = ()
    still: tuple[int, ...] = ()
    unresolved: tuple[int, ...] = ()
    controls_set: ControlSet | None = None
    target: DriveTarget = DriveTarget.FK
    turned_locations: tuple[int, ...] = ()
    """Positions in ``located`` of bones whose location is in armature axes: their
    channel is turned by their rest rotation."""

    @property
    def controls_kind(self) -> str:
        """Which kind of controls the plan keys (:mod:`.rig_controls`)."""
        return LUCY if self.controls_set is None else self.controls_set.kind

    @property
    def keyed_names(self) -> tuple[str, ...]:
        """Every rig bone keyed (location first, then rotation), each once."""
        return tuple(dict.fromkeys(self.names[b] for b in (*self.located, *self.rotated)))


def build_channel_plan(
    character: Character,
    names,
    rest_matrices: np.ndarray,
    parents,
    deform: set[str],
    target: DriveTarget | str = DriveTarget.IK,
    turns: np.ndarray | None = None,
    controls: ControlSet | None = None,
    parent_follow: Mapping[int, int] | None = None,
    armature_location=(),
) -> ChannelPlan:
    """The plan for ``character``'s poses on the rig whose bones are ``names`` with rest
    matrices (B, 4, 4) (armature space) and ``parents``; ``target`` "auto", "ik" or "fk"
    (auto: IK where ``controls`` has a full IK set, else FK); ``turns`` the reference-pose
    turns of a T- or A-pose rig (None: none); ``controls`` the rig's control set (None:
    Lucy's where the rig has her controls, else its deform bones); ``parent_follow``
    (rig parent -> the rig bone it moves rigidly with, -1: at rest) for the parents the
    plan lists as ``unresolved``; ``armature_location`` the bones whose location channel
    is in armature axes, not their own (``Bone.use_local_location`` off)."""
    names = tuple(names)
    if target not in tuple(DriveTarget):
        raise ChannelPlanError(f"target {target!r}: expected {choices(DriveTarget)}")
    if controls is None:
        controls = lucy_controls(names, "")
    target = resolve_target(controls, target)
    if target is DriveTarget.IK and not controls.has_ik:
        raise ChannelPlanError(f"{controls.missing_ik}: bake with target 'fk' (live: drive FK)")
    rest_matrices = np.asarray(rest_matrices, dtype=float)
    fields = {
        "character": character,
        "names": names,
        "rest_rotations": quat.from_matrix(rest_matrices[:, :3, :3]),
        "rest_heads": rest_matrices[:, :3, 3].copy(),
        "parents": np.asarray(parents, dtype=int),
        "turns": _turns(turns),
        "controls_set": controls,
        "target": target,
    }
    if controls.kind in (LUCY, DEFORM):
        fields.update(_lucy_fields(character, names, fields, deform, target))
    else:
        fields.update(
            _control_fields(character, names, fields, deform, target, controls, parent_follow)
        )
    axes = set(armature_location)
    fields["turned_locations"] = tuple(
        k for k, b in enumerate(fields["located"]) if names[b] in axes
    )
    fields["live"] = _live_plan(fields)
    return ChannelPlan(**fields)


def _turns(turns: np.ndarray | None) -> np.ndarray | None:
    if turns is None:
        return None
    turns = np.asarray(turns, dtype=float)
    return None if np.abs(turns - quat.IDENTITY).max() < 1e-12 else turns


def _above_hips(character: Character, names, index: dict, parents) -> tuple[str, list]:
    """The hips bone's name and the rig bones it hangs from, top first."""
    hips_name = character.bone_names[character.roles["hips"]]
    above = []
    bone = index.get(hips_name, -1)
    while bone >= 0 and parents[bone] >= 0:
        bone = int(parents[bone])
        above.append(names[bone])
    return hips_name, above[::-1]


def _displaced(character: Character, names, parents, copied, rotated: list[str]) -> list[str]:
    """The rotated rig bones taking the core's pose whose rig parent is not the bone they
    hang from in the character (:func:`.character.kinematic_parents`: an IK rig's foot
    hanging from its root): rotating them leaves them where their rig parent carries
    them, so they are keyed with location too (the solved head, in that parent's space)."""
    keyed = set(rotated)
    out = []
    for rig_bone, char_bone in copied:
        rig_parent = names[parents[rig_bone]] if parents[rig_bone] >= 0 else None
        above = int(character.parents[char_bone])
        char_parent = character.bone_names[above] if above >= 0 else None
        if rig_parent != char_parent and names[rig_bone] in keyed:
            out.append(names[rig_bone])
    return out


def _lucy_fields(character, names, fields, deform, target) -> dict:
    """The plan's fields for Lucy's rig and for a rig keyed on its deform bones."""
    rest_heads, parents = fields["rest_heads"], fields["parents"]
    index = {name: i for i, name in enumerate(names)}
    char_index = {name: i for i, name in enumerate(character.bone_names)}
    special = {"root", "torso", *LIMB_CHAINS, *POLES.values()}
    copied = tuple(
        (b, char_index[name])
        for b, name in enumerate(names)
        if name in char_index and name not in special
    )
    hips_name, above_hips = _above_hips(character, names, index, parents)
    torso = None
    if "torso" in index and hips_name in index:
        # the torso moves rigidly with the hips: its rest offset from them, armature space
        offset = rest_heads[index["torso"]] - rest_heads[index[hips_name]]
        torso = (index["torso"], character.roles["hips"], offset)
    controls = tuple(
        (limb, index[control], char_index[end], index.get(POLES[control], -1))
        for limb, (control, (_, _, end)) in enumerate(LIMB_CHAINS.items())
        if control in index and end in char_index
    )
    rotated_names, located_names = keyed_bones(names, deform, target, hips_name, above_hips)
    located_names += _displaced(character, names, parents, copied, rotated_names)
    return {
        "rotated": tuple(index[n] for n in rotated_names),
        "located": tuple(index[n] for n in dict.fromkeys(located_names)),
        "copied": copied,
        "torso": torso,
        "controls": controls,
    }


def _control_fields(character, names, fields, deform, target, controls, parent_follow) -> dict:
    """The plan's fields for a rig driven through its own controls (:mod:`.rig_controls`)."""
    rest_heads, parents = fields["rest_heads"], fields["parents"]
    index = {name: i for i, name in enumerate(names)}
    char_index = {name: i for i, name in enumerate(character.bone_names)}
    followers_spec = [
        f for f in controls.followers(target) if f.control in index and f.bone in char_index
    ]
    poles = (
        tuple((limb, index[p]) for limb, p in controls.poles if p in index)
        if target is DriveTarget.IK
        else ()
    )
    still = [n for n in controls.still(target) if n in index]
    special = {f.control for f in followers_spec} | {names[p] for _, p in poles} | set(still)
    copied = ()
    rotated_names, located_names = [], []
    if controls.keys_deform:
        copied = tuple(
            (b, char_index[name])
            for b, name in enumerate(names)
            if name in char_index and name not in special
        )
        keyed = set(deform) - special
        if target is DriveTarget.IK:
            keyed -= controls.solved_by_ik
        hips_name, above_hips = _above_hips(character, names, index, parents)
        rotated_names, located_names = keyed_bones(names, keyed, "fk", hips_name, above_hips)
        located_names += _displaced(character, names, parents, copied, rotated_names)
    elif "root" in index:
        rotated_names, located_names = ["root"], ["root"]
    rotated_names += [f.control for f in followers_spec] + still
    located_names += [f.control for f in followers_spec if f.located]
    located_names += [names[p] for _, p in poles]
    followers = tuple(
        (
            index[f.control],
            char_index[f.bone],
            rest_heads[index[f.control]] - rest_heads[index[f.bone]],
        )
        for f in followers_spec
    )
    rotated = tuple(index[n] for n in dict.fromkeys(rotated_names))
    located = tuple(index[n] for n in dict.fromkeys(located_names))
    computed = {b for b, _ in copied} | {b for b, _, _ in followers}
    if "root" in index:
        computed.add(index["root"])
    derived = _derived(parent_follow or {}, computed, rest_heads)
    computed |= {b for b, _, _ in derived}
    still_set = {index[n] for n in still}
    unresolved = tuple(
        sorted(
            {
                int(parents[b])
                for b in (*rotated, *located)
                if b not in still_set and parents[b] >= 0 and int(parents[b]) not in computed
            }
        )
    )
    return {
        "rotated": rotated,
        "located": located,
        "copied": copied,
        "torso": None,
        "controls": (),
        "followers": followers,
        "poles": poles,
        "derived": derived,
        "still": tuple(rotated.index(index[n]) for n in still),
        "unresolved": unresolved,
    }


def _derived(parent_follow: Mapping[int, int], computed: set, rest_heads) -> tuple:
    """``parent_follow`` as (bone, source, rest offset) with every source before the bones
    that follow it; a source never computed makes its followers stay at rest."""
    out, placed, pending = [], set(computed), dict(parent_follow)
    while pending:
        ready = [b for b, src in pending.items() if src < 0 or src in placed]
        if not ready:
            ready = list(pending)  # a cycle or an unknown source: at rest
            for b in ready:
                pending[b] = -1
        for b in sorted(ready):
            src = pending.pop(b)
            offset = np.zeros(3) if src < 0 else rest_heads[b] - rest_heads[src]
            out.append((int(b), int(src), offset))
            placed.add(b)
    return tuple(out)


def _live_plan(f: dict) -> LiveChannelPlan:
    """The float copies of a channel plan's fields ``f`` (see :class:`LiveChannelPlan`)."""
    c: Character = f["character"]
    rest_q = tuple(tuple(q) for q in f["rest_rotations"].tolist())
    rest_heads = tuple(tuple(h) for h in f["rest_heads"].tolist())
    parents = tuple(f["parents"].tolist())
    needed = set(_heads_needed(c, f))
    # Character forward kinematics (CharacterPose.bone_heads) as floats: parent first.
    hips = c.roles["hips"]
    char_fk = []
    for b, parent in enumerate(c.parents.tolist()):
        if b not in needed:
            continue
        if parent < 0 or b == hips:
            char_fk.append(
                ForwardStep(b, -1, tuple((c.rest_heads[b] - c.rest_heads[hips]).tolist()))
            )
        else:
            offset = tuple((c.rest_heads[b] - c.rest_heads[parent]).tolist())
            char_fk.append(ForwardStep(b, parent, offset))
    located = []
    for b in f["located"]:
        parent = parents[b]
        offset = None
        if parent >= 0:
            offset = tuple(np.subtract(rest_heads[b], rest_heads[parent]).tolist())
        located.append(LocatedFloats(b, parent, offset))
    torso, frame = f["torso"], c.frame
    return LiveChannelPlan(
        frame=None
        if frame.is_identity
        else FrameFloats(
            tuple(np.asarray(frame.rotation, float).tolist()),
            float(frame.scale),
            tuple(np.asarray(frame.offset, float).tolist()),
        ),
        turns=None if f["turns"] is None else tuple(tuple(q) for q in f["turns"].tolist()),
        rest_rotations=rest_q,
        rest_heads=rest_heads,
        inverse_rest=tuple(rot.quat_conjugate(q) for q in rest_q),
        parents=parents,
        char_fk=tuple(char_fk),
        located=tuple(located),
        torso=None if torso is None else TorsoFloats(torso[0], torso[1], tuple(torso[2].tolist())),
        followers=tuple((b, ch, tuple(o.tolist())) for b, ch, o in f.get("followers", ())),
        derived=tuple((b, src, tuple(o.tolist())) for b, src, o in f.get("derived", ())),
    )


def armature_space_pose(plan: ChannelPlan, pose: CharacterPose) -> tuple[np.ndarray, np.ndarray]:
    """Every rig bone's armature-space change from rest (N, B, 4) (w, x, y, z) and head
    (N, B, 3) metres (the rig conventions of the module docstring)."""
    frame = plan.character.frame
    rotations = pose.rotations if plan.turns is None else quat.multiply(pose.rotations, plan.turns)
    pose_heads = frame.points_to_armature(pose.bone_heads())
    pose_rotations = frame.deltas_to_armature(rotations)
    ik_poles = frame.points_to_armature(pose.ik_poles)
    n = len(pose)
    rest_heads = plan.rest_heads
    deltas = np.broadcast_to(quat.IDENTITY, (n, len(plan.names), 4)).copy()
    heads = np.broadcast_to(rest_heads, (n, *rest_heads.shape)).copy()
    if plan.copied:
        rig_bones, char_bones = (list(column) for column in zip(*plan.copied, strict=True))
        deltas[:, rig_bones] = pose_rotations[:, char_bones]
        heads[:, rig_bones] = pose_heads[:, char_bones]
    if plan.torso is not None:
        torso, hips, offset = plan.torso
        delta = pose_rotations[:, hips]
        # the rigid motion taking the hips from rest to pose, applied to the torso
        deltas[:, torso] = delta
        heads[:, torso] = pose_heads[:, hips] + quat.rotate(delta, offset)
    for limb, control, end, pole in plan.controls:
        deltas[:, control] = pose_rotations[:, end]
        heads[:, control] = pose_heads[:, end]
        if pole >= 0:
            # the core's pole lies in the limb's bend plane, as the rig's poles do at rest
            heads[:, pole] = ik_poles[:, limb]
    _own_controls(plan, deltas, heads, pose_rotations, pose_heads, ik_poles)
    return deltas, heads


def _own_controls(plan, deltas, heads, rotations, pose_heads, ik_poles) -> None:
    """The followers, derived parents and poles of a rig's own controls into ``deltas``
    and ``heads`` (N, B, ...), from the character's armature-space ``rotations`` and
    ``pose_heads`` (N, C, ...) and the limbs' ``ik_poles`` (N, 4, 3)."""
    for bone, char, offset in plan.followers:
        delta = rotations[:, char]
        deltas[:, bone] = delta
        heads[:, bone] = pose_heads[:, char] + quat.rotate(delta, offset)
    for bone, source, offset in plan.derived:
        if source >= 0:
            delta = deltas[:, source]
            deltas[:, bone] = delta
            heads[:, bone] = heads[:, source] + quat.rotate(delta, offset)
    for limb, pole in plan.poles:
        heads[:, pole] = ik_poles[:, limb]


def _heads_needed(c: Character, f) -> tuple[int, ...]:
    """The character bones whose heads :func:`channels` reads (``f``: the
    :class:`ChannelPlan` or its fields by name): those that place a located rig bone or
    its parent, or a control that follows them (and the bones they hang from, parent
    first)."""

    def get(name, default=()):
        return f.get(name, default) if isinstance(f, dict) else getattr(f, name)

    parents, located, copied = get("parents"), get("located"), get("copied")
    torso, controls = get("torso", None), get("controls")
    rig_needed = set(located) | {int(parents[b]) for b in located if parents[b] >= 0}
    rig_needed |= {src for _, src, _ in get("derived") if src >= 0}
    wanted = {char for rig, char in copied if rig in rig_needed}
    if torso is not None and torso[0] in rig_needed:
        wanted.add(torso[1])
    wanted |= {end for _, control, end, _ in controls if control in rig_needed}
    wanted |= {char for _, char, _ in get("followers")}
    hips = c.roles["hips"]
    chain = set()
    for b in wanted:
        while b >= 0 and b not in chain:
            chain.add(b)
            b = -1 if b == hips else int(c.parents[b])
    return tuple(b for b in range(len(c.bone_names)) if b in chain)  # parents come first


def _some_bone_heads(pose: CharacterPose, bones: tuple[int, ...]) -> np.ndarray:
    """:meth:`CharacterPose.bone_heads` for ``bones`` only (each with its ancestors, parent
    first; the same arithmetic, so the same values); the other heads are left zero."""
    c = pose.character
    heads = np.zeros((len(pose), len(c.bone_names), 3))
    hips = c.roles["hips"]
    for b in bones:
        parent = c.parents[b]
        if parent < 0 or b == hips:
            heads[:, b] = pose.hips_position + (c.rest_heads[b] - c.rest_heads[hips])
            continue
        offset = c.rest_heads[b] - c.rest_heads[parent]
        heads[:, b] = heads[:, parent] + quat.rotate(pose.rotations[:, parent], offset)
    return heads


def channels(
    plan: ChannelPlan, pose: CharacterPose, continuity: QuaternionContinuity | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Pose-bone channels for N frames: rotation_quaternion (N, len(rotated), 4) of the
    rotated bones and location (N, len(located), 3) of the located ones, in the plan's
    order; quaternions sign-continuous over frames. A take converted block by block
    passes one ``continuity`` for all its blocks: the signs then continue across them
    exactly as over the whole take.

    The same as :func:`armature_space_pose` then :func:`.pose_space.local_channels`, but
    only for what is keyed: the heads of the bones that place a located bone (forward
    kinematics for those alone) and the rotations of the rotated bones."""
    frame = plan.character.frame
    identity = frame.is_identity  # then its maps change nothing (the live path skips too)
    rotations = pose.rotations if plan.turns is None else quat.multiply(pose.rotations, plan.turns)
    needed = _heads_needed(plan.character, plan)
    pose_heads = _some_bone_heads(pose, needed)
    ik_poles = pose.ik_poles
    if not identity:
        pose_heads[:, list(needed)] = frame.points_to_armature(pose_heads[:, list(needed)])
        rotations = frame.deltas_to_armature(rotations)
        ik_poles = frame.points_to_armature(ik_poles)
    n = len(pose)
    rest_heads = plan.rest_heads
    deltas = np.empty((n, len(plan.names), 4))
    deltas[:] = quat.IDENTITY
    heads = np.empty((n, *rest_heads.shape))
    heads[:] = rest_heads
    if plan.copied:
        rig_bones, char_bones = (list(column) for column in zip(*plan.copied, strict=True))
        deltas[:, rig_bones] = rotations[:, char_bones]
        heads[:, rig_bones] = pose_heads[:, char_bones]
    if plan.torso is not None:
        torso, hips, offset = plan.torso
        delta = rotations[:, hips]
        deltas[:, torso] = delta
        heads[:, torso] = pose_heads[:, hips] + quat.rotate(delta, offset)
    for limb, control, end, pole in plan.controls:
        deltas[:, control] = rotations[:, end]
        heads[:, control] = pose_heads[:, end]
        if pole >= 0:
            heads[:, pole] = ik_poles[:, limb]
    _own_controls(plan, deltas, heads, rotations, pose_heads, ik_poles)
    rotation, location = local_channels(
        deltas,
        heads,
        plan.rest_rotations,
        plan.rest_heads,
        plan.parents,
        located=plan.located,
        continuous=continuity is None,
        rotated=plan.rotated,
    )
    if plan.still:
        rotation[:, list(plan.still)] = quat.IDENTITY  # keyed at rest
    if continuity is not None:
        rotation = continuity(rotation)
    location = location[:, list(plan.located)]
    for k in plan.turned_locations:
        location[:, k] = quat.rotate(plan.rest_rotations[plan.located[k]], location[:, k])
    return rotation, location


def channels_one(
    plan: ChannelPlan, pose: CharacterPose, previous_rotation: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Float twin of :func:`channels` for one frame (``len(pose) == 1``). Quaternion
    signs follow ``previous_rotation`` (the last frame's rotations, as returned here) the
    way :func:`channels` makes them continuous over a take; without it each keeps the
    sign the conversion gives."""
    live = plan.live
    rotations = [tuple(q) for q in pose.rotations[0].tolist()]
    hips_position = tuple(pose.hips_position[0].tolist())
    char_heads: list = [None] * len(rotations)
    for b, parent, offset in live.char_fk:
        if parent < 0:
            char_heads[b] = (
                hips_position[0] + offset[0],
                hips_position[1] + offset[1],
                hips_position[2] + offset[2],
            )
        else:
            r = rot.quat_rotate(rotations[parent], offset)
            h = char_heads[parent]
            char_heads[b] = (h[0] + r[0], h[1] + r[1], h[2] + r[2])
    if live.turns is not None:
        rotations = [
            rot.quat_multiply(q, turn) for q, turn in zip(rotations, live.turns, strict=True)
        ]
    poles = pose.ik_poles[0].tolist() if plan.controls or plan.poles else []
    if live.frame is not None:
        # The character frame back to the armature's: p_a = R^-1 (p - offset) / scale,
        # delta_a = R^-1 delta R.
        frame_q, scale, offset = live.frame
        inverse = rot.quat_conjugate(frame_q)

        def to_armature(p):
            r = rot.quat_rotate(inverse, (p[0] - offset[0], p[1] - offset[1], p[2] - offset[2]))
            return (r[0] / scale, r[1] / scale, r[2] / scale)

        char_heads = [None if h is None else to_armature(h) for h in char_heads]
        poles = [to_armature(p) for p in poles]
        rotations = [rot.quat_multiply(rot.quat_multiply(inverse, q), frame_q) for q in rotations]
    count = len(plan.names)
    deltas = [rot.IDENTITY] * count
    heads = list(live.rest_heads)
    for rig_bone, char_bone in plan.copied:
        deltas[rig_bone] = rotations[char_bone]
        heads[rig_bone] = char_heads[char_bone]
    if live.torso is not None:
        torso, hips, offset = live.torso
        delta = rotations[hips]
        deltas[torso] = delta
        r = rot.quat_rotate(delta, offset)
        h = char_heads[hips]
        heads[torso] = (h[0] + r[0], h[1] + r[1], h[2] + r[2])
    if plan.controls:
        for limb, control, end, pole in plan.controls:
            deltas[control] = rotations[end]
            heads[control] = char_heads[end]
            if pole >= 0:
                heads[pole] = tuple(poles[limb])
    for bone, char, offset in live.followers:
        delta = rotations[char]
        deltas[bone] = delta
        r = rot.quat_rotate(delta, offset)
        h = char_heads[char]
        heads[bone] = (h[0] + r[0], h[1] + r[1], h[2] + r[2])
    for bone, source, offset in live.derived:
        if source >= 0:
            delta = deltas[source]
            deltas[bone] = delta
            r = rot.quat_rotate(delta, offset)
            h = heads[source]
            heads[bone] = (h[0] + r[0], h[1] + r[1], h[2] + r[2])
    for limb, pole in plan.poles:
        heads[pole] = tuple(poles[limb])
    parents, rest_q, inverse_rest = live.parents, live.rest_rotations, live.inverse_rest
    multiply, conjugate = rot.quat_multiply, rot.quat_conjugate
    out_rotation = []
    for b in plan.rotated:
        parent = parents[b]
        relative = deltas[b] if parent < 0 else multiply(conjugate(deltas[parent]), deltas[b])
        out_rotation.append(multiply(multiply(inverse_rest[b], relative), rest_q[b]))
    for k in plan.still:
        out_rotation[k] = rot.IDENTITY  # keyed at rest
    if previous_rotation is not None:
        previous = previous_rotation.reshape(-1, 4).tolist()
        out_rotation = [
            q
            if q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3] >= 0.0
            else (-q[0], -q[1], -q[2], -q[3])
            for q, p in zip(out_rotation, previous, strict=True)
        ]
    out_location = []
    for b, parent, offset in live.located:
        head = heads[b]
        if parent >= 0:
            offset_rotation = multiply(deltas[parent], rest_q[b])
            r = rot.quat_rotate(deltas[parent], offset)
            h = heads[parent]
            origin = (h[0] + r[0], h[1] + r[1], h[2] + r[2])
        else:
            offset_rotation = rest_q[b]
            origin = live.rest_heads[b]
        out_location.append(
            rot.quat_rotate_inverse(
                offset_rotation, (head[0] - origin[0], head[1] - origin[1], head[2] - origin[2])
            )
        )
    for k in plan.turned_locations:
        out_location[k] = rot.quat_rotate(rest_q[plan.located[k]], out_location[k])
    rotation = np.fromiter(itertools.chain.from_iterable(out_rotation), float)
    location = np.fromiter(itertools.chain.from_iterable(out_location), float)
    return rotation.reshape(1, -1, 4), location.reshape(1, -1, 3)
