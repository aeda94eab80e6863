"""Real third-party rigs for the Blender-side tests and the production-rigs bench.

Each rig is imported exactly as an animator's Blender imports it: Blender's bundled
glTF importer (``io_scene_gltf2``) for ``.vrm``/``.glb`` (it takes a ``.vrm`` by that
name: a VRM is a glb), the bundled FBX importer (``io_scene_fbx``) for ``.fbx``, and
Blender's bundled Rigify for the generated Rigify rig (its human metarig, then
``pose.rigify_generate``). The fetched files are data, looked for under
``../shared/data/rigs/`` (the team's shared data, beside ``../shared/data/mocap``) and
then ``tests/data/rigs/`` (a local copy, never committed: see that folder's
``SOURCES.md``); a rig whose file is in neither is skipped by name, saying where it was
looked for.

Every :class:`RealRig` also names, by hand and from the file itself, the bones the
measures need (which bone is really the left knee, which way the character faces at
rest): the ground truth the product's own detection is judged against, never taken
from it. Distances are metres in Blender's world frame, Z up.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RIG_DIRS = (REPO.parent / "shared" / "data" / "rigs", REPO / "tests" / "data" / "rigs")
RIGIFY = "rigify"


@dataclass(frozen=True)
class RealRig:
    """One real rig and its hand-checked anatomy.

    ``file``: the file name under a rig folder (None: generated, Rigify). ``bones``:
    anatomical role -> the rig's bone, for ``hips``, ``head`` and per side (``.L``, the
    character's own left, ``.R``) ``thigh``, ``shin``, ``foot``, ``upper_arm``,
    ``forearm``, ``hand`` and ``knuckle`` (the middle finger's base: the palm's centre is
    half way from the hand's head to it). ``facing``: the world direction the character
    faces at rest (a unit vector, Z zero). ``height_from``: ``"mesh"`` (its skinned mesh's
    rest extent) or ``"bones"`` (bone heads and authored tails: Rigify's, not an
    importer's)."""

    name: str
    what: str
    file: str | None
    bones: dict[str, str]
    facing: tuple[float, float, float]
    height_from: str = "mesh"
    keyed_prefixes: tuple[str, ...] = field(default_factory=tuple)  # its controls' names


def _sided(pattern: dict[str, str]) -> dict[str, str]:
    """Role -> bone for both sides from ``{role: "name{s}"}`` with ``{L}``/``{R}`` forms."""
    out = {}
    for role, form in pattern.items():
        if "{" not in form:
            out[role] = form
            continue
        for side in ("L", "R"):
            out[f"{role}.{side}"] = form.format(s=side, l=side.lower())
    return out


GODETTE = RealRig(
    name="godette_vrm0",
    what="VRM 0.x (glTF) low-poly Godette, skinned, T-pose, faces +Y after import",
    file="Godette_vrm_v4.vrm",
    bones=_sided(
        {
            "hips": "pelvis_Armature",
            "head": "head_Armature",
            "thigh": "thigh.{l}_Armature",
            "shin": "shin.{l}_Armature",
            "foot": "foot.{l}_Armature",
            "upper_arm": "upper_arm.{l}_Armature",
            "forearm": "lowerarm.{l}_Armature",
            "hand": "hand.{l}_Armature",
            "knuckle": "f2a.{l}_Armature",
        }
    ),
    facing=(0.0, 1.0, 0.0),
)

ADVENTURER = RealRig(
    name="quaternius_adventurer",
    what="glTF Quaternius Adventurer (Ultimate Modular Women), skinned, T-pose, faces -Y; "
    "its feet and knee poles are bones of the root (the IK rig's targets, constraints lost)",
    file="Adventurer.gltf",
    bones=_sided(
        {
            "hips": "Hips",
            "head": "Head",
            "thigh": "UpperLeg.{s}",
            "shin": "LowerLeg.{s}",
            "foot": "Foot.{s}",
            "upper_arm": "UpperArm.{s}",
            "forearm": "LowerArm.{s}",
            "hand": "Wrist.{s}",
            "knuckle": "Middle1.{s}",
        }
    ),
    facing=(0.0, -1.0, 0.0),
)

RIGIFY_RIG = RealRig(
    name="rigify_generated",
    what="Blender's bundled Rigify: the human metarig, generated (DEF- bones driven)",
    file=None,
    bones=_sided(
        {
            "hips": "DEF-spine",
            "head": "DEF-spine.006",
            "thigh": "DEF-thigh.{s}",
            "shin": "DEF-shin.{s}",
            "foot": "DEF-foot.{s}",
            "upper_arm": "DEF-upper_arm.{s}",
            "forearm": "DEF-forearm.{s}",
            "hand": "DEF-hand.{s}",
            "knuckle": "DEF-f_middle.01.{s}",
        }
    ),
    facing=(0.0, -1.0, 0.0),
    height_from="bones",
    keyed_prefixes=("_fk", "_ik", "torso", "hips", "chest", "neck", "head", "tweak"),
)

RIGS = {rig.name: rig for rig in (GODETTE, ADVENTURER, RIGIFY_RIG)}


def rig_file(rig: RealRig) -> Path | None:
    """The rig's file in the first rig folder that has it (None: absent, or generated)."""
    if rig.file is None:
        return None
    for folder in RIG_DIRS:
        path = folder / rig.file
        if path.is_file():
            return path
    return None


def missing_reason(rig: RealRig) -> str | None:
    """Why the rig cannot be loaded here (None: it can)."""
    if rig.file is None or rig_file(rig) is not None:
        return None
    where = " or ".join(str(d) for d in RIG_DIRS)
    return (
        f"real rig file {rig.file} ({rig.name}) not found in {where} "
        "(see tests/data/rigs/SOURCES.md)"
    )


def load(bpy, rig: RealRig):
    """Import (or generate) ``rig`` into the current scene; returns its armature object,
    left active and selected in Object mode. Raises FileNotFoundError when its file is
    absent (call :func:`missing_reason` first to skip instead)."""
    if bpy.context.object is not None and bpy.context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    before = set(bpy.data.objects)
    if rig.file is None:
        # addon_utils.enable("rigify") alone leaves Rigify's rig parameters unregistered
        # (generate then fails on 'make_custom_pivot'): the preferences operator does not.
        bpy.ops.preferences.addon_enable(module="rigify")
        bpy.ops.object.armature_human_metarig_add()
        bpy.ops.pose.rigify_generate()
        arm = bpy.context.object
    else:
        path = rig_file(rig)
        if path is None:
            raise FileNotFoundError(missing_reason(rig))
        if path.suffix.lower() == ".fbx":
            bpy.ops.import_scene.fbx(filepath=str(path))
        else:
            bpy.ops.import_scene.gltf(filepath=str(path))
        new = [o for o in bpy.data.objects if o not in before and o.type == "ARMATURE"]
        if len(new) != 1:
            raise RuntimeError(f"{path}: the import made {len(new)} armatures, expected one")
        arm = new[0]
    if arm.type != "ARMATURE" or any(b not in arm.data.bones for b in rig.bones.values()):
        absent = [b for b in rig.bones.values() if b not in arm.data.bones]
        raise RuntimeError(f"{rig.name}: armature {arm.name!r} lacks bones {absent}")
    for obj in bpy.context.selected_objects:
        obj.select_set(False)
    bpy.context.view_layer.objects.active = arm
    arm.select_set(True)
    return arm


def skinned_meshes(bpy, arm) -> list:
    """The mesh objects deformed by ``arm`` (an Armature modifier on it): not the
    importer's bone-shape helpers or Rigify's widgets."""
    return [
        obj
        for obj in bpy.data.objects
        if obj.type == "MESH"
        and any(m.type == "ARMATURE" and m.object == arm for m in obj.modifiers)
    ]


def save_blend(bpy, rig: RealRig, path: Path) -> str:
    """A fresh file holding only ``rig`` (and, for Rigify, its metarig), saved to
    ``path``; returns the armature's name."""
    bpy.ops.wm.read_homefile(use_empty=True)
    arm = load(bpy, rig)
    name = arm.name
    # Rigify leaves its metarig beside the generated rig; the file keeps only the rig an
    # animator animates, so "the armature in the file" is not in doubt.
    for obj in [o for o in bpy.data.objects if o.type == "ARMATURE" and o is not arm]:
        bpy.data.objects.remove(obj)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return name


# --- measuring a baked take from Blender's evaluated pose and mesh -----------------------

GOALS = {  # criterion -> (goal, how it is read)
    "clap_gap": (0.06, "largest palm gap at the performer's claps / height, < goal"),
    "knees_forward": (
        0.95,
        "share of frames with both knees in front of the hip-ankle line, > goal",
    ),
    "elbows_agree": (0.95, "share of bent-elbow frames bending the performer's way, > goal"),
    "foot_slide": (0.01, "largest planted-foot move per frame at 30 fps / height, < goal"),
    "mesh_below_floor": (0.01, "deepest evaluated mesh vertex below the rest floor (m), < goal"),
    "palm_travel": (0.05, "largest palm travel from the first frame / height (moves), > goal"),
}
AT_LEAST = ("knees_forward", "elbows_agree", "palm_travel")  # goals a number must exceed
STRAIGHT = 0.01  # a knee or elbow nearer its limb's root-to-tip line than this x height is straight
MESH_EVERY = 3  # frames between two reads of the evaluated mesh


def rest_extent(bpy, arm, rig: RealRig) -> tuple[float, float]:
    """The rig's (floor Z, height) in metres, world frame, at rest: its skinned mesh's
    lowest and highest vertex, or (``height_from`` "bones") its deform bones' heads and
    authored tails. Never from an importer's made-up tails."""
    if rig.height_from == "mesh":
        arm.data.pose_position = "REST"
        bpy.context.view_layer.update()
        low, high = _mesh_z_range(bpy, arm)
        arm.data.pose_position = "POSE"
        bpy.context.view_layer.update()
        return low, high - low
    import numpy as np

    points = [
        arm.matrix_world @ point
        for bone in arm.data.bones
        if bone.use_deform
        for point in (bone.head_local, bone.tail_local)
    ]
    z = np.array([p[2] for p in points])
    return float(z.min()), float(z.max() - z.min())


def _mesh_z_range(bpy, arm) -> tuple[float, float]:
    import numpy as np

    depsgraph = bpy.context.evaluated_depsgraph_get()
    low, high = np.inf, -np.inf
    for obj in skinned_meshes(bpy, arm):
        evaluated = obj.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        evaluated.to_mesh_clear()
        m = np.array(evaluated.matrix_world)
        z = co.reshape(-1, 3) @ m[2, :3] + m[2, 3]
        if len(z):
            low, high = min(low, float(z.min())), max(high, float(z.max()))
    return low, high


def keyed_bones(arm) -> set[str]:
    """The pose bones the armature's assigned action keys (its slot's channels)."""
    data = arm.animation_data
    if data is None or data.action is None:
        return set()
    curves = []
    for layer in getattr(data.action, "layers", ()):
        for strip in layer.strips:
            bag = strip.channelbag(data.action_slot)
            if bag is not None:
                curves.extend(bag.fcurves)
    if not curves and hasattr(data.action, "fcurves"):
        curves = list(data.action.fcurves)
    names = set()
    for curve in curves:
        path = curve.data_path
        if path.startswith('pose.bones["'):
            names.add(path[len('pose.bones["') :].split('"]', 1)[0])
    return names


def sample(bpy, arm, rig: RealRig, frames) -> dict:
    """World joint heads (N, 3) per role of ``rig.bones`` and the palms, at each scene
    frame of ``frames``, and the evaluated mesh's lowest Z every ``MESH_EVERY`` frames
    (NaN between), from Blender's evaluated pose."""
    import numpy as np

    scene = bpy.context.scene
    n = len(frames)
    heads = {role: np.zeros((n, 3)) for role in rig.bones}
    mesh_low = np.full(n, np.nan)
    meshes = bool(skinned_meshes(bpy, arm))
    mw = arm.matrix_world
    for i, frame in enumerate(frames):
        scene.frame_set(int(frame))
        for role, bone in rig.bones.items():
            heads[role][i] = tuple(mw @ arm.pose.bones[bone].head)
        if meshes and i % MESH_EVERY == 0:
            mesh_low[i] = _mesh_z_range(bpy, arm)[0]
    for side in ("L", "R"):
        heads[f"palm.{side}"] = 0.5 * (heads[f"hand.{side}"] + heads[f"knuckle.{side}"])
    return {"heads": heads, "mesh_low": mesh_low, "has_mesh": meshes}


def body_frame(left_point, right_point):
    """Unit forward, left and up (N, 3) of a body whose left and right hips are given
    (Z up): forward = left x up."""
    import numpy as np

    left = left_point - right_point
    left[:, 2] = 0.0
    left /= np.linalg.norm(left, axis=1, keepdims=True)
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), left.shape)
    return np.cross(left, up), left, up


def _bend(root, middle, tip):
    """The middle joint's offset (N, 3) from the root-to-tip line."""
    import numpy as np

    axis = tip - root
    axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-12)
    offset = middle - root
    return offset - np.sum(offset * axis, axis=1, keepdims=True) * axis


def measure(samples: dict, truth, floor: float, height: float) -> dict:
    """Each criterion's number (see :data:`GOALS`) of one baked take. ``truth``: the
    performer's :class:`GroundTruth` at the same frames (joints and contacts)."""
    import numpy as np

    h = samples["heads"]
    out: dict[str, float | None] = {}
    claps = np.asarray(truth.contacts["LM-palm.L~LM-palm.R"], bool)
    if claps.any():
        gap = np.linalg.norm(h["palm.L"] - h["palm.R"], axis=1)
        out["clap_gap"] = float(gap[claps].max() / height)
        out["clap_frames"] = int(claps.sum())
    else:
        out["clap_gap"] = None
    forward, *_ = body_frame(h["thigh.L"], h["thigh.R"])
    knee_ok = np.ones(len(forward), bool)
    for side in ("L", "R"):
        bend = _bend(h[f"thigh.{side}"], h[f"shin.{side}"], h[f"foot.{side}"])
        knee_ok &= np.sum(bend * forward, axis=1) > -STRAIGHT * height
    out["knees_forward"] = float(knee_ok.mean())
    j = truth.joints
    p_forward, p_left, p_up = body_frame(j["hip.L"], j["hip.R"])
    c_forward, c_left, c_up = body_frame(h["thigh.L"], h["thigh.R"])
    agree, counted = 0, 0
    stature = float(np.linalg.norm(j["head"] - j["ankle.L"], axis=1).max())
    for side in ("L", "R"):
        pb = _bend(j[f"shoulder.{side}"], j[f"elbow.{side}"], j[f"wrist.{side}"])
        cb = _bend(h[f"upper_arm.{side}"], h[f"forearm.{side}"], h[f"hand.{side}"])
        p_local = np.stack([np.sum(pb * a, axis=1) for a in (p_forward, p_left, p_up)], 1)
        c_local = np.stack([np.sum(cb * a, axis=1) for a in (c_forward, c_left, c_up)], 1)
        bent = (np.linalg.norm(pb, axis=1) > STRAIGHT * stature) & (
            np.linalg.norm(cb, axis=1) > STRAIGHT * height
        )
        counted += int(bent.sum())
        agree += int((np.sum(p_local * c_local, axis=1)[bent] > 0).sum())
    out["elbows_agree"] = agree / counted if counted else None
    worst = 0.0
    for side in ("L", "R"):
        planted = np.asarray(truth.contacts[f"foot.{side}~floor"], bool)
        both = planted[1:] & planted[:-1]
        step = np.linalg.norm(np.diff(h[f"foot.{side}"][:, :2], axis=0), axis=1)
        if both.any():
            worst = max(worst, float(step[both].max()))
    out["foot_slide"] = worst / height
    if samples["has_mesh"]:
        out["mesh_below_floor"] = float(max(0.0, floor - np.nanmin(samples["mesh_low"])))
    else:
        out["mesh_below_floor"] = None
    travel = np.linalg.norm(h["palm.L"] - h["palm.L"][0], axis=1)
    out["palm_travel"] = float(travel.max() / height)  # a rig that never moves: 0
    out["height"] = height
    return out


def passes(criterion: str, value) -> bool | None:
    """Whether ``value`` meets the criterion's goal (None: not measurable on this rig)."""
    if value is None:
        return None
    goal = GOALS[criterion][0]
    return value > goal if criterion in AT_LEAST else value < goal


# --- the product path: ``lucy bake`` as a user runs it, then the measures ----------------

BAKE_FPS = 30
CLAP_CLIP = "cmu_daz/14_17.bvh"  # claps in front of the chest at 1.8, 3.0-3.3, 6.7-6.9 s
WALK_CLIP = "cmu_daz/16_15.bvh"  # a plain straight walk, about 4 steps
TAKE_SECONDS = 8
CONTROL_MARKS = ("_fk", "_ik")
DEFORM_PREFIXES = ("DEF-", "ORG-", "MCH-")


def record_take(python: str, clip: Path, out: Path) -> Path:
    """``lucy-bridge record`` of the first ``TAKE_SECONDS`` of a BVH clip, as fast as it
    goes (the bridge's own command, this interpreter's)."""
    import subprocess

    argv = [python, "-m", "lucy_live.bridge", "record", "--source", f"bvh://{clip}?speed=max"]
    argv += ["--out", str(out), "--seconds", str(TAKE_SECONDS), "--quiet-network"]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"recording {clip} failed: {result.stderr}{result.stdout}")
    return out


def run_bake(python: str, take: Path, blend: Path, out: Path, *extra: str):
    """``lucy bake TAKE --rig BLEND --out OUT --fps 30 EXTRA...``; the finished process."""
    import subprocess

    argv = [python, "-m", "lucy_live.addon.cli", "bake", str(take), "--rig", str(blend)]
    argv += ["--out", str(out), "--fps", str(BAKE_FPS), *extra]
    return subprocess.run(argv, capture_output=True, text=True, timeout=600, check=False)


def keyed_on_controls(rig: RealRig, keyed: set[str]) -> bool | None:
    """Rigs with controls (Rigify): every keyed bone is a control, never a ``DEF-``,
    ``ORG-`` or ``MCH-`` bone, and FK or IK controls are among them. None: the rig has
    no controls (its deform bones are what an animator keys)."""
    if not rig.keyed_prefixes:
        return None
    if not keyed or any(name.startswith(DEFORM_PREFIXES) for name in keyed):
        return False
    return any(mark in name for name in keyed for mark in CONTROL_MARKS)


def measure_baked(bpy, rig: RealRig, arm_name: str, out: Path, truth_at) -> dict:
    """Open the baked ``out`` .blend and measure its armature ``arm_name`` (see
    :func:`measure`); ``truth_at(frames)`` gives the performer's ground truth at the
    baked frames (counted from the first key)."""
    import numpy as np

    bpy.ops.wm.open_mainfile(filepath=str(out))
    arm = bpy.data.objects[arm_name]
    keyed = keyed_bones(arm)
    if arm.animation_data is None or arm.animation_data.action is None:
        return {"error": f"no action on {arm_name!r} after the bake", "keyed": 0}
    start, end = (round(v) for v in arm.animation_data.action.frame_range)
    frames = np.arange(start, end + 1)
    floor, height = rest_extent(bpy, arm, rig)
    samples = sample(bpy, arm, rig, frames)
    result = measure(samples, truth_at(len(frames)), floor, height)
    result["keyed"] = len(keyed)
    result["keyed_on_controls"] = keyed_on_controls(rig, keyed)
    result["mode"] = arm.mode
    return result


def bake_and_measure(bpy, python, rig, arm_name, blend, take, out, truth_at, *extra) -> dict:
    """The product path on one rig and take: ``lucy bake`` then :func:`measure_baked`.
    A refused bake gives ``{"refused": its error line}``."""
    done = run_bake(python, take, blend, out, *extra)
    lines = (done.stdout + done.stderr).splitlines()
    if done.returncode != 0:
        errors = [line for line in lines if "error" in line.lower()] or lines[-1:]
        return {"refused": errors[-1] if errors else f"exit {done.returncode}"}
    result = measure_baked(bpy, rig, arm_name, out, truth_at)
    result["said"] = [line for line in lines if line.startswith(("INFO", "WARNING"))]
    return result


def truth_for(performers, take_io, clip: Path, take: Path):
    """``truth_at(n)``: the performer's ground truth at the take's first ``n`` frames at
    ``BAKE_FPS`` (``performers``: the bridge's performers module, ``take_io``: the
    add-on's), as the bake keys them."""
    import numpy as np

    performer = performers.open_performer(f"bvh://{clip}?speed=max")
    first = take_io.load_take(take).times_s[0]

    def truth_at(n: int):
        return performer.ground_truth(first + np.arange(n) / BAKE_FPS)

    return truth_at
