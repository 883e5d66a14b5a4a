"""Main-thread only: turns a native result into Blender data. Until the patch stage exists, the
layout is shown as a curve object (the chosen separatrices) parented to the mesh, which itself is
left untouched."""

import bpy

LAYOUT_SUFFIX = "_QuadLayout"


def show_layout_curves(obj, curves):
    """Create or replace the layout curve object of `obj`; returns it (or None without curves)."""
    name = obj.name + LAYOUT_SUFFIX
    old = bpy.data.objects.get(name)
    if old is not None and old.get("quadmatch_layout_of") == obj.name:
        old_data = old.data
        bpy.data.objects.remove(old)
        if old_data is not None and old_data.users == 0:
            bpy.data.curves.remove(old_data)
    if not curves:
        return None
    data = bpy.data.curves.new(name, type="CURVE")
    data.dimensions = "3D"
    diagonal = max(obj.dimensions) if max(obj.dimensions) > 0 else 1.0
    data.bevel_depth = 0.002 * diagonal
    for points in curves:
        spline = data.splines.new("POLY")
        spline.points.add(len(points) - 1)
        flat = [0.0] * (4 * len(points))
        for i, p in enumerate(points):
            flat[4 * i:4 * i + 4] = (float(p[0]), float(p[1]), float(p[2]), 1.0)
        spline.points.foreach_set("co", flat)
    layout = bpy.data.objects.new(name, data)
    layout["quadmatch_layout_of"] = obj.name
    layout.color = (0.9, 0.15, 0.1, 1.0)
    for collection in obj.users_collection:
        collection.objects.link(layout)
    layout.parent = obj  # curves are in the mesh's local coordinates
    return layout
