"""Operators: thin wrappers that gather options and call plain functions."""

from __future__ import annotations

import bpy

from ...rigs.build_lucy import ARMATURE_NAME, build_lucy_rig
from ..blender.render_setup import RenderOptions, setup_render


class LUCY_OT_build_rig(bpy.types.Operator):
    """Build the Lucy skeleton rig (armature, bone meshes, IK controls, landmarks)"""

    bl_idname = "lucy.build_rig"
    bl_label = "Build Lucy Rig"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT" and ARMATURE_NAME not in bpy.data.objects

    def execute(self, context):
        arm = build_lucy_rig(context.scene)
        self.report({"INFO"}, f"Lucy built with {len(arm.data.bones)} bones")
        return {"FINISHED"}


class LUCY_OT_setup_render(bpy.types.Operator):
    """Set up EEVEE to render Lucy over key blue (or transparent) for keying"""

    bl_idname = "lucy.setup_render"
    bl_label = "Set Up Keying Render"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = context.scene.lucy
        options = RenderOptions(
            resolution=(settings.render_width, settings.render_height),
            fps=settings.render_fps,
            transparent=settings.render_transparent,
        )
        setup_render(context.scene, options)
        self.report({"INFO"}, "Keying render set up (EEVEE, Standard view, key blue)")
        return {"FINISHED"}


CLASSES = (LUCY_OT_build_rig, LUCY_OT_setup_render)
