"""Sidebar panel and menu entry: drawing only."""

import bpy

from .ops_generate import QUADMATCH_OT_layout, QUADMATCH_OT_select_boundaries, QUADMATCH_OT_select_flawed


class QUADMATCH_PT_main(bpy.types.Panel):
    bl_label = "QuadMatch"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "QuadMatch"

    def draw(self, context):
        layout = self.layout
        layout.operator(QUADMATCH_OT_layout.bl_idname, icon="MESH_GRID")
        layout.operator(QUADMATCH_OT_select_boundaries.bl_idname, icon="EDGESEL")
        if QUADMATCH_OT_select_flawed.poll(context):  # an invalid layout's flawed patches
            layout.operator(QUADMATCH_OT_select_flawed.bl_idname, icon="ERROR")
        layout.operator("mesh.quadmatch_repair", icon="TOOL_SETTINGS")
        last = context.scene.quadmatch_last_run
        if last.summary:
            box = layout.box()
            for line in last.summary.split("\n"):
                box.label(text=line)


def menu_entry(self, context):
    self.layout.operator(QUADMATCH_OT_layout.bl_idname, icon="MESH_GRID")


classes = (QUADMATCH_PT_main,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_object.append(menu_entry)


def unregister():
    bpy.types.VIEW3D_MT_object.remove(menu_entry)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
