"""Main-thread only: turns a native result into Blender data. Until the patch stage exists, the
layout is shown as a curve object (the chosen separatrices) parented to the mesh, which itself is
left untouched."""

import bpy

LAYOUT_SUFFIX = "_QuadLayout"


def _remove_previous(obj):
    """Delete the layout object an earlier run made for `obj` (only ours); returns the name to use."""
    name = obj.name + LAYOUT_SUFFIX
    old = bpy.data.objects.get(name)
    if old is not None and old.get("quadmatch_layout_of") == obj.name:
        data = old.data
        bpy.data.objects.remove(old)
        if data is not None and data.users == 0:
            (bpy.data.meshes if isinstance(data, bpy.types.Mesh) else bpy.data.curves).remove(data)
    return name


def show_layout_curves(obj, curves):
    """Create or replace the layout curve object of `obj`; returns it (or None without curves)."""
    name = _remove_previous(obj)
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


def _patch_colors(count):
    """Distinct, deterministic colours per patch (golden-ratio hues)."""
    import colorsys

    return [colorsys.hsv_to_rgb((0.618033988749895 * k) % 1.0, 0.6, 0.9) for k in range(count)]


def build_layout_object(obj, layout_mesh):
    """A new mesh object with the split mesh: seams on the patch boundaries, the per-patch UV map
    "QuadLayout", the face attribute "quad_patch" and a corner colour per patch. The original object
    is left as it is. Replaces the object made by an earlier run."""
    import numpy as np

    name = _remove_previous(obj)
    vertices = np.asarray(layout_mesh["vertices"], dtype=np.float32)
    triangles = np.asarray(layout_mesh["triangles"], dtype=np.int32)
    patch = np.asarray(layout_mesh["patch"], dtype=np.int32)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.ravel())
    mesh.loops.add(3 * len(triangles))
    mesh.loops.foreach_set("vertex_index", triangles.ravel())
    mesh.polygons.add(len(triangles))
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * len(triangles), 3, dtype=np.int32))
    mesh.polygons.foreach_set("loop_total", np.full(len(triangles), 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    uv = mesh.uv_layers.new(name="QuadLayout")
    uv.data.foreach_set("uv", np.asarray(layout_mesh["uv"], dtype=np.float32).ravel())
    mesh.uv_layers.active = uv
    attribute = mesh.attributes.new("quad_patch", "INT", "FACE")
    attribute.data.foreach_set("value", patch)
    # Seams: edges whose vertex pair is a layout edge.
    seam_pairs = {tuple(sorted(p)) for p in np.asarray(layout_mesh["seam_edges"]).tolist()}
    edge_vertices = np.empty(2 * len(mesh.edges), dtype=np.int32)
    mesh.edges.foreach_get("vertices", edge_vertices)
    edge_vertices = np.sort(edge_vertices.reshape(-1, 2), axis=1)
    mesh.edges.foreach_set("use_seam", np.array([tuple(e) in seam_pairs for e in edge_vertices.tolist()], dtype=bool))
    colors = np.array(_patch_colors(int(patch.max()) + 1 if len(patch) else 1), dtype=np.float32)
    corner_colors = np.ones((len(triangles), 3, 4), dtype=np.float32)
    corner_colors[:, :, :3] = colors[patch][:, None, :]
    color = mesh.attributes.new("quad_patch_color", "FLOAT_COLOR", "CORNER")
    color.data.foreach_set("color", corner_colors.ravel())
    layout = bpy.data.objects.new(name, mesh)
    layout["quadmatch_layout_of"] = obj.name
    layout.matrix_world = obj.matrix_world.copy()
    for collection in obj.users_collection:
        collection.objects.link(layout)
    return layout
