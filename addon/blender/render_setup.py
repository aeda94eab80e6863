"""Render setup for keying: EEVEE, Lucy over pure key blue (or transparent film).

The background must come out as exactly (0, 0, 1) in the 8-bit output so a keyer can pull
it: the Standard view transform (no Filmic/AgX tone curve), no look, exposure 0, gamma 1
and no dither. The world is key blue only for camera rays; for lighting it is a neutral
grey, so no blue spills onto the bones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import bpy
from mathutils import Vector

KEY_BLUE = (0.0, 0.0, 1.0)
WORLD_NAME = "Lucy key"
CAMERA_NAME = "Lucy camera"
AMBIENT_GREY = (0.12, 0.12, 0.12)


@dataclass(frozen=True)
class RenderOptions:
    """What `lucy render` and the render-setup operator configure."""

    resolution: tuple[int, int] = (1920, 1080)  # pixels, width x height
    fps: int = 30
    transparent: bool = False  # transparent film instead of the key-blue background
    samples: int = 16  # EEVEE anti-aliasing samples per pixel


def eevee_engine_id() -> str:
    """EEVEE's engine identifier: ``BLENDER_EEVEE_NEXT`` in 4.2-4.5, ``BLENDER_EEVEE`` in 5.0."""
    engines = {
        e.identifier for e in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items
    }
    return "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in engines else "BLENDER_EEVEE"


def key_world() -> bpy.types.World:
    """The key world, made or remade: key blue (0, 0, 1) for camera rays and the Workbench
    background, a neutral grey for lighting."""
    world = bpy.data.worlds.get(WORLD_NAME) or bpy.data.worlds.new(WORLD_NAME)
    if bpy.app.version < (5, 0, 0) and not world.use_nodes:
        world.use_nodes = True  # deprecated (always on) from Blender 5.0
    nodes = world.node_tree.nodes
    links = world.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputWorld")
    light_path = nodes.new("ShaderNodeLightPath")
    ambient = nodes.new("ShaderNodeBackground")
    ambient.inputs["Color"].default_value = (*AMBIENT_GREY, 1.0)
    key = nodes.new("ShaderNodeBackground")
    key.inputs["Color"].default_value = (*KEY_BLUE, 1.0)
    key.inputs["Strength"].default_value = 1.0
    mix = nodes.new("ShaderNodeMixShader")
    links.new(light_path.outputs["Is Camera Ray"], mix.inputs["Fac"])
    links.new(ambient.outputs["Background"], mix.inputs[1])
    links.new(key.outputs["Background"], mix.inputs[2])
    links.new(mix.outputs["Shader"], out.inputs["Surface"])
    world.color = KEY_BLUE
    return world


def _look_at(obj: bpy.types.Object, target: Vector) -> None:
    direction = target - obj.location
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()


def _armature_of(obj: bpy.types.Object) -> bpy.types.Object | None:
    """The armature that carries ``obj``: its parent chain, or an Armature modifier."""
    parent = obj.parent
    while parent is not None:
        if parent.type == "ARMATURE":
            return parent
        parent = parent.parent
    for modifier in getattr(obj, "modifiers", ()):
        if modifier.type == "ARMATURE" and modifier.object is not None:
            return modifier.object
    return None


def _character_points(scene: bpy.types.Scene) -> list[Vector]:
    """World points that outline the character: the bounding-box corners of every visible
    mesh carried by an armature (Lucy's bone meshes ride on her bones), and, for an
    armature with no such mesh, its posed bones. Props, the default cube and lights are
    not the character and are never framed."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    armatures = [o for o in scene.objects if o.type == "ARMATURE" and not o.hide_render]
    points: list[Vector] = []
    dressed = set()
    for obj in scene.objects:
        if obj.type != "MESH" or obj.hide_render:
            continue
        armature = _armature_of(obj)
        if armature is None or armature not in armatures:
            continue
        dressed.add(armature.name)
        evaluated = obj.evaluated_get(depsgraph)
        points += [evaluated.matrix_world @ Vector(c) for c in evaluated.bound_box]
    for armature in armatures:
        if armature.name in dressed:
            continue
        evaluated = armature.evaluated_get(depsgraph)
        for bone in evaluated.pose.bones:
            points += [evaluated.matrix_world @ bone.head, evaluated.matrix_world @ bone.tail]
    return points


def _subject_bounds(scene: bpy.types.Scene) -> tuple[Vector, Vector]:
    """World bounding box of the character (metres): the meshes its armatures carry."""
    points = _character_points(scene)
    if not points:  # no character: a 1.05 m figure at the origin
        return Vector((-0.3, -0.2, 0.0)), Vector((0.3, 0.2, 1.05))
    lo = Vector(tuple(min(p[i] for p in points) for i in range(3)))
    hi = Vector(tuple(max(p[i] for p in points) for i in range(3)))
    return lo, hi


def frame_camera(scene: bpy.types.Scene, camera: bpy.types.Object, margin: float = 1.15) -> None:
    """Point ``camera`` at the character (its armature and the meshes it carries, nothing
    else) from a three-quarter front view, filling the frame with ``margin`` to spare."""
    lo, hi = _subject_bounds(scene)
    centre = (lo + hi) / 2
    height = (hi.z - lo.z) * margin
    width = max(hi.x - lo.x, hi.y - lo.y) * margin
    cam = camera.data
    aspect = scene.render.resolution_x / scene.render.resolution_y
    half_h = math.atan(cam.sensor_width / 2 / cam.lens / max(aspect, 1.0))  # vertical half-FOV
    half_w = math.atan(cam.sensor_width / 2 / cam.lens * min(aspect, 1.0))
    distance = max(height / 2 / math.tan(half_h), width / 2 / math.tan(half_w)) + width / 2
    view_dir = Vector((0.45, -1.0, 0.12)).normalized()
    camera.location = centre + view_dir * distance
    _look_at(camera, centre)


def _is_tracked(camera: bpy.types.Object | None) -> bool:
    """A camera animated from tracking data (a baked take): it must not be re-framed."""
    return (
        camera is not None
        and camera.animation_data is not None
        and camera.animation_data.action is not None
    )


def setup_render(scene: bpy.types.Scene, options: RenderOptions = RenderOptions()) -> None:
    """Configure ``scene`` for a keyable EEVEE render of Lucy (idempotent)."""
    render = scene.render
    render.engine = eevee_engine_id()
    render.resolution_x, render.resolution_y = options.resolution
    render.resolution_percentage = 100
    render.fps = options.fps
    render.fps_base = 1.0
    render.dither_intensity = 0.0
    render.film_transparent = options.transparent
    image = render.image_settings
    image.file_format = "PNG"
    image.color_mode = "RGBA" if options.transparent else "RGB"
    image.color_depth = "8"
    scene.display_settings.display_device = "sRGB"
    view = scene.view_settings
    view.view_transform = "Standard"
    view.look = "None"
    view.exposure = 0.0
    view.gamma = 1.0
    view.use_curve_mapping = False
    scene.eevee.taa_render_samples = options.samples
    scene.world = key_world()

    if not _is_tracked(scene.camera):
        # No studio camera driven by a take: frame Lucy with our own camera.
        camera = bpy.data.objects.get(CAMERA_NAME)
        if camera is None:
            cam_data = bpy.data.cameras.new(CAMERA_NAME)
            cam_data.lens = 50.0
            cam_data.sensor_width = 36.0
            camera = bpy.data.objects.new(CAMERA_NAME, cam_data)
            scene.collection.objects.link(camera)
        scene.camera = camera
        frame_camera(scene, camera)

    if "Lucy key light" not in bpy.data.objects:
        for name, energy, rotation in (
            ("Lucy key light", 2.2, (math.radians(50), 0.0, math.radians(30))),
            ("Lucy fill light", 0.5, (math.radians(70), 0.0, math.radians(-60))),
        ):
            light = bpy.data.lights.new(name, "SUN")
            light.energy = energy
            light.angle = math.radians(8)
            obj = bpy.data.objects.new(name, light)
            obj.rotation_euler = rotation
            scene.collection.objects.link(obj)
