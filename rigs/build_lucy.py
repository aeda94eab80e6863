"""Build the Lucy rig in Blender from :mod:`rigs.lucy_layout` and :mod:`rigs.bone_meshes`.

Deterministic: the same proportions give the same armature, meshes, controls and
landmarks every time. The result, in the collection ``Lucy``:

- armature object ``Lucy`` (deform bones + controls ``root``, ``torso``, ``hand_ik.*``,
  ``foot_ik.*``, ``elbow_pole.*``, ``knee_pole.*``), in bone collections ``Deform``,
  ``Fingers`` and ``Controls``;
- Blender IK constraints (chain of 2, pole target) on the forearms and shins, and Copy
  Rotation from the IK controls on the hands and feet; each limb's IK/FK switch is the
  custom property ``ik_fk`` on its IK control (1 = IK, 0 = FK), driving the influence;
- one mesh object per bone (``BONE-<bone>``), rigidly parented to it, bone-coloured;
- landmark empties (``LM-...``) parented to bones, on the body surface.
"""

from __future__ import annotations

import bpy
from mathutils import Matrix, Vector

from .bone_meshes import build_bone_meshes
from .lucy_layout import IK_FK_PROPERTY, LUCY_LAYOUT, LucyLayout

COLLECTION_NAME = "Lucy"
ARMATURE_NAME = "Lucy"
BONE_COLOUR = (0.80, 0.74, 0.62, 1.0)  # linear RGBA: aged ivory, like fossil bone


def _signed_angle(u: Vector, v: Vector, normal: Vector) -> float:
    angle = u.angle(v)
    if u.cross(v).angle(normal) < 1.0:
        angle = -angle
    return angle


def pole_angle(base_bone, tip_bone, pole_location: Vector) -> float:
    """The IK pole angle (radians) that keeps a two-bone chain in its rest pose.

    Blender measures the pole angle from the chain root's X axis to the pole direction
    projected on the plane normal to the root bone; the pole here lies in the limb's
    bend plane, so the rest pose solves to itself.
    """
    pole_normal = (tip_bone.tail - base_bone.head).cross(pole_location - base_bone.head)
    projected_pole_axis = pole_normal.cross(base_bone.tail - base_bone.head)
    return _signed_angle(base_bone.x_axis, projected_pole_axis, base_bone.tail - base_bone.head)


def _bone_material() -> bpy.types.Material:
    mat = bpy.data.materials.get("Lucy bone") or bpy.data.materials.new("Lucy bone")
    mat.diffuse_color = BONE_COLOUR
    mat.roughness = 0.55
    if bpy.app.version < (5, 0, 0) and not mat.use_nodes:
        mat.use_nodes = True  # deprecated (always on) from Blender 5.0
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = BONE_COLOUR
        bsdf.inputs["Roughness"].default_value = 0.55
    return mat


def _link(obj: bpy.types.Object, collection: bpy.types.Collection) -> None:
    collection.objects.link(obj)


def _add_edit_bones(arm_obj: bpy.types.Object, layout: LucyLayout) -> None:
    view_layer = bpy.context.view_layer
    view_layer.objects.active = arm_obj
    arm_obj.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    edit_bones = arm_obj.data.edit_bones
    for spec in layout.bones:
        eb = edit_bones.new(spec.name)
        eb.head = spec.head
        eb.tail = spec.tail
        eb.align_roll(Vector(spec.z_axis))
        eb.use_deform = spec.deform
        if spec.parent:
            eb.parent = edit_bones[spec.parent]
            eb.use_connect = spec.connected
    # Pole angles need the edit-mode bone axes; stash them on the armature for later.
    for chain in layout.ik_chains:
        tip = edit_bones[chain.tip_bone]
        base = tip.parent
        pole = edit_bones[chain.pole]
        arm_obj.data[f"_pole_angle:{chain.tip_bone}"] = pole_angle(base, tip, pole.head)
    bpy.ops.object.mode_set(mode="OBJECT")


def _assign_bone_collections(arm: bpy.types.Armature, layout: LucyLayout) -> None:
    collections = {name: arm.collections.new(name) for name in ("Deform", "Fingers", "Controls")}
    collections["Fingers"].is_visible = True
    for spec in layout.bones:
        bone = arm.bones[spec.name]
        if not spec.deform:
            collections["Controls"].assign(bone)
        elif spec.name.startswith(("thumb.", "f_")):
            collections["Fingers"].assign(bone)
        else:
            collections["Deform"].assign(bone)


def _influence_driver(arm_obj: bpy.types.Object, constraint, control: str) -> None:
    """Drive a constraint's influence from the IK control's ``ik_fk`` property."""
    fcurve = constraint.driver_add("influence")
    driver = fcurve.driver
    driver.type = "AVERAGE"  # no Python expression: works with auto-run scripts off
    var = driver.variables.new()
    var.name = IK_FK_PROPERTY  # AVERAGE: the name is only a label
    var.type = "SINGLE_PROP"
    var.targets[0].id_type = "OBJECT"
    var.targets[0].id = arm_obj
    var.targets[0].data_path = f'pose.bones["{control}"]["{IK_FK_PROPERTY}"]'


def _add_constraints(arm_obj: bpy.types.Object, layout: LucyLayout) -> None:
    pose_bones = arm_obj.pose.bones
    for pb in pose_bones:
        pb.rotation_mode = "QUATERNION"
    for chain in layout.ik_chains:
        control = pose_bones[chain.target]
        control[IK_FK_PROPERTY] = 1.0
        control.id_properties_ui(IK_FK_PROPERTY).update(
            min=0.0,
            max=1.0,
            soft_min=0.0,
            soft_max=1.0,
            description="IK/FK switch: 1 follows the IK control, 0 uses the FK bone rotations",
        )
        ik = pose_bones[chain.tip_bone].constraints.new("IK")
        ik.name = "IK"
        ik.target = arm_obj
        ik.subtarget = chain.target
        ik.pole_target = arm_obj
        ik.pole_subtarget = chain.pole
        ik.pole_angle = arm_obj.data[f"_pole_angle:{chain.tip_bone}"]
        ik.chain_count = 2
        ik.use_tail = True
        ik.use_stretch = False
        _influence_driver(arm_obj, ik, chain.target)
        orient = pose_bones[chain.orient_bone].constraints.new("COPY_ROTATION")
        orient.name = "IK orientation"
        orient.target = arm_obj
        orient.subtarget = chain.target
        orient.target_space = "WORLD"
        orient.owner_space = "WORLD"
        _influence_driver(arm_obj, orient, chain.target)
        del arm_obj.data[f"_pole_angle:{chain.tip_bone}"]


def _bone_tail_matrix(arm_obj: bpy.types.Object, bone_name: str) -> Matrix:
    """World matrix a child parented to ``bone_name`` (parent_type 'BONE') sees at rest."""
    bone = arm_obj.data.bones[bone_name]
    return arm_obj.matrix_world @ bone.matrix_local @ Matrix.Translation((0.0, bone.length, 0.0))


def _parent_to_bone(child: bpy.types.Object, arm_obj: bpy.types.Object, bone_name: str) -> None:
    child.parent = arm_obj
    child.parent_type = "BONE"
    child.parent_bone = bone_name
    child.matrix_parent_inverse = _bone_tail_matrix(arm_obj, bone_name).inverted()


def _add_bone_meshes(
    arm_obj: bpy.types.Object, layout: LucyLayout, collection: bpy.types.Collection
) -> None:
    material = _bone_material()
    meshes = build_bone_meshes(layout)
    for bone_name in sorted(meshes):
        data = meshes[bone_name]
        mesh = bpy.data.meshes.new(f"BONE-{bone_name}")
        mesh.from_pydata(data.vertex_array().tolist(), [], data.faces)
        mesh.validate(clean_customdata=False)
        mesh.materials.append(material)
        mesh.shade_smooth()
        obj = bpy.data.objects.new(f"BONE-{bone_name}", mesh)
        _link(obj, collection)
        _parent_to_bone(obj, arm_obj, bone_name)
        obj.hide_select = True  # animators pose the armature, not the bones' meshes


def _add_landmarks(
    arm_obj: bpy.types.Object, layout: LucyLayout, collection: bpy.types.Collection
) -> None:
    for lm in layout.landmarks:
        empty = bpy.data.objects.new(lm.name, None)
        empty.empty_display_type = "SPHERE"
        empty.empty_display_size = 0.008
        _link(empty, collection)
        _parent_to_bone(empty, arm_obj, lm.bone)
        empty.matrix_basis = Matrix.Translation(lm.position)


def build_lucy_rig(
    scene: bpy.types.Scene | None = None, layout: LucyLayout = LUCY_LAYOUT
) -> bpy.types.Object:
    """Build the whole Lucy rig into ``scene`` (default: the context scene).

    Returns the armature object. Raises ``RuntimeError`` when the scene already holds an
    object named ``Lucy`` (build into a new file or delete the old rig first).
    """
    scene = scene or bpy.context.scene
    if ARMATURE_NAME in bpy.data.objects:
        raise RuntimeError(
            f"an object named {ARMATURE_NAME!r} already exists; build Lucy into a new file"
        )
    collection = bpy.data.collections.new(COLLECTION_NAME)
    scene.collection.children.link(collection)
    arm = bpy.data.armatures.new(ARMATURE_NAME)
    arm.display_type = "OCTAHEDRAL"
    arm_obj = bpy.data.objects.new(ARMATURE_NAME, arm)
    arm_obj.show_in_front = True
    _link(arm_obj, collection)
    if bpy.context.object is not None and bpy.context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    _add_edit_bones(arm_obj, layout)
    _assign_bone_collections(arm, layout)
    _add_constraints(arm_obj, layout)
    _add_bone_meshes(arm_obj, layout, collection)
    _add_landmarks(arm_obj, layout, collection)
    bpy.context.view_layer.update()
    return arm_obj
