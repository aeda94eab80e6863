"""The N-panel in the 3D viewport's sidebar, tab "Lucy"."""

from __future__ import annotations

import bpy

IK_CONTROLS = ("hand_ik.L", "hand_ik.R", "foot_ik.L", "foot_ik.R")


class LUCY_PT_main(bpy.types.Panel):
    bl_label = "Lucy Live"
    bl_idname = "LUCY_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"

    def draw(self, context):
        layout = self.layout
        layout.operator("lucy.build_rig", icon="ARMATURE_DATA")
        rig = context.scene.objects.get("Lucy")
        if rig is not None and rig.type == "ARMATURE":
            box = layout.box()
            box.label(text="IK/FK (1 = IK)")
            for name in IK_CONTROLS:
                pose_bone = rig.pose.bones.get(name)
                if pose_bone is not None and "ik_fk" in pose_bone:
                    box.prop(pose_bone, '["ik_fk"]', text=name, slider=True)


class LUCY_PT_render(bpy.types.Panel):
    bl_label = "Render"
    bl_idname = "LUCY_PT_render"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_main"

    def draw(self, context):
        settings = context.scene.lucy
        layout = self.layout
        row = layout.row(align=True)
        row.prop(settings, "render_width")
        row.prop(settings, "render_height")
        layout.prop(settings, "render_fps")
        layout.prop(settings, "render_transparent")
        layout.operator("lucy.setup_render", icon="RENDER_STILL")


class LUCY_PT_takes(bpy.types.Panel):
    bl_label = "Takes"
    bl_idname = "LUCY_PT_takes"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_main"

    def draw(self, context):
        layout = self.layout
        layout.operator("lucy.bake_take", icon="ACTION")
        obj = context.object
        action = obj.animation_data.action if obj and obj.animation_data else None
        if action is not None and "lucy_bake" in action:
            layout.label(text=f"Baked: {action.name}", icon="CHECKMARK")


CLASSES = (LUCY_PT_main, LUCY_PT_render, LUCY_PT_takes)
