"""Render an OBJ with its vt as a checker (headless Workbench):
    blender --background --factory-startup --python scripts/render_uv.py -- IN.obj OUT.png [elevation_deg azimuth_deg]"""

import math
import sys

import bpy
from mathutils import Vector

args = sys.argv[sys.argv.index("--") + 1:]
src, out = args[0], args[1]
elevation, azimuth = (float(args[2]), float(args[3])) if len(args) > 3 else (30.0, 40.0)
bpy.ops.wm.read_factory_settings(use_empty=True)
if hasattr(bpy.ops.wm, "obj_import"):
    bpy.ops.wm.obj_import(filepath=src)
else:
    bpy.ops.import_scene.obj(filepath=src)
obj = bpy.context.selected_objects[0]
image = bpy.data.images.new("checker", 2, 2)
light, dark = (0.95, 0.75, 0.35, 1.0), (0.15, 0.25, 0.55, 1.0)
image.pixels = [*light, *dark, *dark, *light]
material = bpy.data.materials.new("uv")
material.use_nodes = True
texture = material.node_tree.nodes.new("ShaderNodeTexImage")
texture.image = image
texture.interpolation = "Closest"
bsdf = material.node_tree.nodes["Principled BSDF"]
material.node_tree.links.new(texture.outputs["Color"], bsdf.inputs["Base Color"])
obj.data.materials.clear()
obj.data.materials.append(material)

corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
center = sum(corners, Vector()) / 8
radius = max((c - center).length for c in corners)
scene = bpy.context.scene
cam_data = bpy.data.cameras.new("cam")
camera = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(camera)
e, a = math.radians(elevation), math.radians(azimuth)
camera.location = center + Vector((math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e))) * radius * 3.2
direction = center - camera.location
camera.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
scene.camera = camera
scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.color_type = "TEXTURE"
scene.display.shading.light = "STUDIO"
scene.display.shading.show_cavity = True
scene.render.resolution_x = scene.render.resolution_y = 640
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
