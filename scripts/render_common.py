"""Shared by the headless render scripts: a camera looking at a bounding sphere, and Workbench."""

import math

from mathutils import Vector


def look_at(scene, center, radius, elevation_deg, azimuth_deg, distance=2.7):
    """A camera on the sphere of `distance` x radius around center, at the given elevation/azimuth."""
    import bpy

    camera = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(camera)
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    camera.location = center + Vector((math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e))) * radius * distance
    camera.rotation_euler = (center - camera.location).to_track_quat("-Z", "Y").to_euler()
    # Clip planes from the model's size (the defaults, 0.1 to 100, lose a CAD part a few cm across).
    camera.data.clip_start = radius * distance * 0.01
    camera.data.clip_end = radius * distance * 10.0
    scene.camera = camera
    return camera


def workbench(scene, color_type, size, out_path):
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = color_type
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.filepath = out_path
