"""Render a mesh with polylines on it (separatrices, layout curves), headless Workbench:
    blender --background --factory-startup --python scripts/render_lines.py -- MESH.obj LINES.obj OUT.png"""

import math
import sys

import bpy
from mathutils import Vector

mesh_path, lines_path, out = sys.argv[sys.argv.index("--") + 1:][:3]
bpy.ops.wm.read_factory_settings(use_empty=True)


def import_obj(path):
    before = set(bpy.data.objects)
    if hasattr(bpy.ops.wm, "obj_import"):
        bpy.ops.wm.obj_import(filepath=path)
    else:
        bpy.ops.import_scene.obj(filepath=path)
    return [o for o in bpy.data.objects if o not in before]


surface = import_obj(mesh_path)[0]
surface.color = (0.85, 0.85, 0.8, 1)
corners = [surface.matrix_world @ Vector(c) for c in surface.bound_box]
center = sum(corners, Vector()) / 8
radius = max((c - center).length for c in corners)
for obj in import_obj(lines_path):
    bpy.ops.object.select_all(action="DESELECT")
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.convert(target="CURVE")
    obj.data.bevel_depth = radius * 0.0025
    obj.color = (0.8, 0.1, 0.1, 1)
scene = bpy.context.scene
camera = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
scene.collection.objects.link(camera)
e, a = math.radians(25), math.radians(35)
camera.location = center + Vector((math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e))) * radius * 3.2
camera.rotation_euler = (center - camera.location).to_track_quat("-Z", "Y").to_euler()
scene.camera = camera
scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.color_type = "OBJECT"
scene.display.shading.light = "STUDIO"
scene.render.resolution_x = scene.render.resolution_y = 640
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
