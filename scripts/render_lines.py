"""Render a mesh with polylines on it (separatrices, layout curves), headless Workbench:
    blender --background --factory-startup --python scripts/render_lines.py -- MESH.obj LINES.obj OUT.png"""

import sys

import bpy
from mathutils import Vector

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from render_common import look_at, workbench  # noqa: E402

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
look_at(scene, center, radius, 25, 35, distance=3.2)
workbench(scene, "OBJECT", 640, out)
bpy.ops.render.render(write_still=True)
