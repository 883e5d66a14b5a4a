"""Main-thread only: turns a native result into Blender data.

The split mesh is built as a new mesh data-block with the layout (seams on patch boundaries, the UV
map "QuadLayout", the face attribute "quad_patch", a corner colour per patch) and with the user's
data carried over from the faces it came from: UV maps, other attributes and custom normals
interpolated with the barycentric weights the native side reports, materials and smooth flags copied
per face, vertex groups and shape keys interpolated, sharp marks, creases, bevel weights and edge
attributes kept on the edges that lie on a source edge, and every input polygon no layout curve cuts
kept whole. Then it either replaces the active object's mesh (one undo step restores it) or goes into
a new object."""

import bpy
import numpy as np

from .mesh_io import ATTRIBUTE_FIELDS, read_attribute

LAYOUT_SUFFIX = "_QuadLayout"
QUAD_MESH_SUFFIX = "_QuadMesh"
LAYOUT_UV = "QuadLayout"
FLAWED = "quad_patch_flawed"  # face attribute: the faces of non-quad patches and of patches with flipped UVs
# Attributes the split mesh makes itself (or that Blender derives).
_OWN = {"position", "material_index", "sharp_face", "sharp_edge", "quad_patch", "quad_patch_color", "quad_patch_flawed",
        ".edge_verts", ".corner_vert", ".corner_edge", ".select_vert", ".select_edge", ".select_poly"}


def _remove_previous(obj, suffix=LAYOUT_SUFFIX):
    """Delete the layout (or quad mesh) object an earlier run made for `obj` (only ours); returns the
    name to use."""
    name = obj.name + suffix
    old = bpy.data.objects.get(name)
    if old is not None and old.get("quadmatch_layout_of") == obj.name:
        data = old.data
        bpy.data.objects.remove(old)
        if data is not None and data.users == 0:
            (bpy.data.meshes if isinstance(data, bpy.types.Mesh) else bpy.data.curves).remove(data)
    return name


def _patch_colors(count):
    """Distinct, deterministic colours per patch (golden-ratio hues)."""
    import colorsys

    return [colorsys.hsv_to_rgb((0.618033988749895 * k) % 1.0, 0.6, 0.9) for k in range(count)]


def _add_polygons(mesh, loop_total):
    """Polygons over the mesh's loops in order, of loop_total corners each, and their edges. (Blender
    3.6 and later derive each polygon's loop_total from the next one's loop_start, and it is read-only.)"""
    loop_total = np.asarray(loop_total, dtype=np.int32)
    mesh.polygons.add(len(loop_total))
    mesh.polygons.foreach_set("loop_start", (np.cumsum(loop_total) - loop_total).astype(np.int32))
    if not bpy.types.MeshPolygon.bl_rna.properties["loop_total"].is_readonly:
        mesh.polygons.foreach_set("loop_total", loop_total)
    mesh.update(calc_edges=True)


def _add_patch_colors(mesh, corner_patch):
    """The corner colour attribute "quad_patch_color": each corner its patch's colour."""
    colors = np.array(_patch_colors(int(corner_patch.max()) + 1 if len(corner_patch) else 1), dtype=np.float32)
    corner_colors = np.ones((len(corner_patch), 4), dtype=np.float32)
    corner_colors[:, :3] = colors[corner_patch]
    mesh.attributes.new("quad_patch_color", "FLOAT_COLOR", "CORNER").data.foreach_set("color", corner_colors.ravel())


def atlas_uvs(patch, uv, sizes):
    """Per-patch rectangles of their seamless integer sizes (w x h), shelf-packed largest first with
    a margin into [0,1]^2: one texel density for every patch."""
    n = len(sizes)
    if n == 0:
        return uv.astype(np.float32)
    sizes = np.maximum(np.asarray(sizes, dtype=np.float64), 1.0)
    margin = 0.25
    width = np.sqrt(np.sum((sizes[:, 0] + margin) * (sizes[:, 1] + margin))) * 1.1
    width = max(width, sizes[:, 0].max() + margin)
    offset = np.zeros((n, 2))
    x = y = shelf = 0.0
    for k in np.argsort(-sizes[:, 1], kind="stable"):
        if x + sizes[k, 0] > width and x > 0:
            x, y, shelf = 0.0, y + shelf + margin, 0.0
        offset[k] = (x, y)
        x += sizes[k, 0] + margin
        shelf = max(shelf, sizes[k, 1])
    extent = max(width, y + shelf)
    packed = (offset[patch][:, None, :] + uv * sizes[patch][:, None, :]) / extent
    return packed.astype(np.float32)


def _source_loops(source, source_face, source_vertices):
    """Loop index of every (source face, source vertex) pair asked for, shape of source_vertices."""
    loop_vertex = np.empty(len(source.loops), dtype=np.int64)
    source.loops.foreach_get("vertex_index", loop_vertex)
    totals = np.empty(len(source.polygons), dtype=np.int64)
    source.polygons.foreach_get("loop_total", totals)
    polygon_of_loop = np.repeat(np.arange(len(source.polygons), dtype=np.int64), totals)
    nv = max(len(source.vertices), 1)
    keys = polygon_of_loop * nv + loop_vertex
    order = np.argsort(keys)
    query = source_face[:, None].astype(np.int64) * nv + source_vertices
    found = order[np.searchsorted(keys[order], query)]
    return found


def _interpolate(values, index, weights, data_type):
    """values (S, C) at the source elements `index` (F,3,3) combined with `weights` (F,3,3)."""
    if data_type in ("FLOAT", "FLOAT_VECTOR", "FLOAT2", "FLOAT_COLOR", "BYTE_COLOR"):
        return np.einsum("fkj,fkjc->fkc", weights, values[index])
    # Integers and booleans are not blended: the value of the heaviest source element.
    heaviest = np.take_along_axis(index, np.argmax(weights, axis=2)[:, :, None], axis=2)[:, :, 0]
    return values[heaviest]


def _carry_attributes(source, mesh, layout_mesh, corner_loops, corner_vertices, per_loop, polygon_triangle):
    """Generic attributes of the source (point, corner, face domains) onto the split mesh (its loops
    and polygons from the triangle corners by per_loop and polygon_triangle)."""
    source_face = np.asarray(layout_mesh["source_face"])
    weights = np.asarray(layout_mesh["source_weights"])
    triangles = np.asarray(layout_mesh["triangles"])
    uv_names = {layer.name for layer in source.uv_layers}
    carried = []
    for attribute in list(source.attributes):
        name = attribute.name
        if name in _OWN or name.startswith(".") or name in uv_names or attribute.data_type not in ATTRIBUTE_FIELDS:
            continue
        if attribute.domain not in ("POINT", "CORNER", "FACE"):
            continue
        count = {"POINT": len(source.vertices), "CORNER": len(source.loops), "FACE": len(source.polygons)}
        values = read_attribute(attribute, count[attribute.domain])
        if attribute.domain == "FACE":
            out = values[source_face[polygon_triangle]]
            target_domain = "FACE"
        else:
            index = corner_vertices if attribute.domain == "POINT" else corner_loops
            per_corner = _interpolate(values, np.repeat(index[:, None, :], 3, axis=1), weights, attribute.data_type)
            if attribute.domain == "POINT":
                out = np.zeros((len(mesh.vertices), values.shape[1]), dtype=values.dtype)
                out[triangles.ravel()] = per_corner.reshape(-1, values.shape[1])
            else:
                out = per_loop(per_corner)
            target_domain = attribute.domain
        target = mesh.attributes.new(name, attribute.data_type, target_domain)
        field, _ = ATTRIBUTE_FIELDS[attribute.data_type]
        target.data.foreach_set(field, out.astype(values.dtype).ravel())
        carried.append(name)
    return carried


def merged_polygons(layout_mesh):
    """The split mesh's polygons, as the core hands them back: every input polygon the layout leaves
    whole (its triangles lie in one patch and have no vertex of their own, its layout UVs are convex)
    is put back as it was, the others stay triangles; a quad mesh laid out along its quads comes back
    as its quads. Returns (corner (L,): the triangle corner t*3+k each loop takes its vertex and
    corner data from, loop_total (P,), triangle (P,): one triangle of each polygon, for its face data)."""
    return (np.asarray(layout_mesh["polygon_corners"], dtype=np.int64),
            np.asarray(layout_mesh["polygon_sizes"], dtype=np.int32),
            np.asarray(layout_mesh["polygon_triangles"], dtype=np.int64))


def build_layout_mesh(source, layout_mesh, name, uv_mode="PER_PATCH"):
    """The split mesh as a new bpy mesh, with the layout and the user's data of `source`."""
    vertices = np.asarray(layout_mesh["vertices"], dtype=np.float64)
    triangles = np.asarray(layout_mesh["triangles"], dtype=np.int32)
    patch = np.asarray(layout_mesh["patch"], dtype=np.int32)
    source_face = np.asarray(layout_mesh["source_face"], dtype=np.int64)
    source_vertices = np.asarray(layout_mesh["source_vertices"], dtype=np.int64)
    weights = np.asarray(layout_mesh["source_weights"], dtype=np.float64)
    nf = len(triangles)
    corner, loop_total, polygon_triangle = merged_polygons(layout_mesh)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.astype(np.float32).ravel())
    mesh.loops.add(len(corner))
    mesh.loops.foreach_set("vertex_index", triangles.ravel()[corner])
    _add_polygons(mesh, loop_total)
    polygon_patch = patch[polygon_triangle]

    def per_loop(per_triangle_corner):
        """(F, 3, C) values of the triangle corners -> (L, C) values of the loops."""
        values = np.asarray(per_triangle_corner)
        return values.reshape(3 * nf, *values.shape[2:])[corner]

    # Per face: materials and smooth shading of the face it came from.
    for material in source.materials:
        mesh.materials.append(material)
    if len(source.polygons):
        materials = np.empty(len(source.polygons), dtype=np.int32)
        source.polygons.foreach_get("material_index", materials)
        mesh.polygons.foreach_set("material_index", materials[source_face[polygon_triangle]])
        smooth = np.empty(len(source.polygons), dtype=bool)
        source.polygons.foreach_get("use_smooth", smooth)
        mesh.polygons.foreach_set("use_smooth", smooth[source_face[polygon_triangle]])

    # The user's UV maps, interpolated per corner.
    corner_loops = _source_loops(source, source_face, source_vertices) if len(source.loops) else None
    for layer in source.uv_layers:
        if layer.name == LAYOUT_UV:
            continue
        values = np.empty(2 * len(source.loops), dtype=np.float32)
        layer.data.foreach_get("uv", values)
        values = values.reshape(-1, 2)
        per_corner = np.einsum("fkj,fjc->fkc", weights, values[corner_loops])
        target = mesh.uv_layers.new(name=layer.name)
        target.data.foreach_set("uv", per_loop(per_corner).astype(np.float32).ravel())
    carried = _carry_attributes(source, mesh, layout_mesh, corner_loops, source_vertices, per_loop, polygon_triangle)

    # The layout: per-patch UVs (or packed), the patch id, colours, seams.
    uv = np.asarray(layout_mesh["uv"], dtype=np.float64)
    sizes = np.asarray(layout_mesh.get("patch_size", np.ones((int(patch.max()) + 1 if nf else 0, 2))))
    if uv_mode == "ATLAS":
        uv = atlas_uvs(patch, uv, sizes)
    elif uv_mode == "SIZED":  # integer rectangles: lengths agree across every patch boundary
        uv = uv * np.maximum(sizes[patch], 1)[:, None, :]
    layout_uv = mesh.uv_layers.new(name=LAYOUT_UV)
    layout_uv.data.foreach_set("uv", per_loop(uv).astype(np.float32).ravel())
    mesh.uv_layers.active = layout_uv
    mesh.attributes.new("quad_patch", "INT", "FACE").data.foreach_set("value", polygon_patch)
    # An invalid layout's patches that are not quad disks, and patches with flipped UV triangles, to be
    # found and selected.
    flawed = np.concatenate([np.asarray(layout_mesh.get(key, []), dtype=np.int32)
                             for key in ("flawed_patches", "uv_flipped_patches")])
    if len(flawed):
        mesh.attributes.new(FLAWED, "BOOLEAN", "FACE").data.foreach_set("value", np.isin(polygon_patch, flawed))
    _add_patch_colors(mesh, np.repeat(polygon_patch, loop_total))

    edge_vertices = np.empty(2 * len(mesh.edges), dtype=np.int64)
    mesh.edges.foreach_get("vertices", edge_vertices)
    keys = _edge_keys(edge_vertices.reshape(-1, 2), len(vertices))
    seam_keys = _edge_keys(np.asarray(layout_mesh["seam_edges"], dtype=np.int64).reshape(-1, 2), len(vertices))
    mesh.edges.foreach_set("use_seam", np.isin(keys, seam_keys))
    _carry_edge_data(source, mesh, source_edge_of(source, keys, triangles, source_vertices, weights, len(vertices)))
    mesh.validate(clean_customdata=False)
    _carry_shading(source, mesh, weights, corner_loops, per_loop)
    for key in source.keys():  # the user's custom properties of the mesh data
        if not key.startswith("quadmatch_"):
            mesh[key] = source[key]
    mesh["quadmatch_carried_attributes"] = ",".join(carried)
    return mesh


def _carry_shading(source, mesh, weights, corner_loops, per_loop):
    """Auto smooth (Blender 3.x; 4.1 has none) and custom split normals, interpolated per corner from
    the source's corner normals and normalized."""
    for name in ("use_auto_smooth", "auto_smooth_angle"):
        if hasattr(source, name):
            setattr(mesh, name, getattr(source, name))
    if not source.has_custom_normals or corner_loops is None:
        return
    if hasattr(source, "calc_normals_split"):  # 3.x keeps corner normals only when asked (4.1 always)
        source.calc_normals_split()
    normals = np.empty(3 * len(source.loops), dtype=np.float32)
    source.loops.foreach_get("normal", normals)
    if hasattr(source, "free_normals_split"):
        source.free_normals_split()  # the user's mesh as it was
    normals = normals.reshape(-1, 3).astype(np.float64)
    per_corner = per_loop(np.einsum("fkj,fjc->fkc", weights, normals[corner_loops]))
    length = np.linalg.norm(per_corner, axis=1, keepdims=True)
    per_corner = np.where(length > 1e-12, per_corner / np.maximum(length, 1e-12), 0.0)
    mesh.normals_split_custom_set(per_corner.tolist())


def _edge_keys(pairs, n):
    """One int64 per unordered vertex pair (rows of `pairs`), for vectorised membership tests."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return np.minimum(pairs[:, 0], pairs[:, 1]) * max(n, 1) + np.maximum(pairs[:, 0], pairs[:, 1])


def source_edge_of(source, edge_keys, triangles, source_vertices, weights, n):
    """Per split edge (its key), the source edge it lies on, or -1 (inside a source face): both its
    ends have zero weight on the same corner k of a source triangle, and the other two corners are
    the ends of a source edge (not a diagonal the triangulation added)."""
    found = np.full(len(edge_keys), -1, dtype=np.int64)
    if len(source.edges) == 0 or len(triangles) == 0:
        return found
    src_edges = np.empty(2 * len(source.edges), dtype=np.int64)
    source.edges.foreach_get("vertices", src_edges)
    src_keys = _edge_keys(src_edges.reshape(-1, 2), len(source.vertices))
    src_order = np.argsort(src_keys)
    order = np.argsort(edge_keys)
    zero = weights < 1e-9
    for a in range(3):
        b = (a + 1) % 3
        for k in range(3):
            candidate = zero[:, a, k] & zero[:, b, k]
            src = _edge_keys(np.stack([source_vertices[candidate, (k + 1) % 3], source_vertices[candidate, (k + 2) % 3]],
                                      axis=1), len(source.vertices))
            at = np.minimum(np.searchsorted(src_keys, src, sorter=src_order), len(src_keys) - 1)
            on_edge = src_keys[src_order[at]] == src
            split = _edge_keys(np.stack([triangles[candidate, a], triangles[candidate, b]], axis=1), n)[on_edge]
            where = np.minimum(np.searchsorted(edge_keys, split, sorter=order), len(edge_keys) - 1)
            hit = edge_keys[order[where]] == split
            found[order[where[hit]]] = src_order[at[on_edge][hit]]
    return found


def _carry_edge_data(source, mesh, src_edge):
    """Sharp marks, creases and bevel weights (Blender 3.x edge properties) and generic edge
    attributes (4.x keeps creases and bevel weights there) of the source edges the split edges lie on;
    edges inside a source face get none."""
    inside = src_edge < 0
    index = np.maximum(src_edge, 0)
    for name, dtype in (("use_edge_sharp", bool), ("crease", np.float32), ("bevel_weight", np.float32)):
        if name not in bpy.types.MeshEdge.bl_rna.properties or len(source.edges) == 0:
            continue
        values = np.empty(len(source.edges), dtype=dtype)
        source.edges.foreach_get(name, values)
        if name != "use_edge_sharp" and not values.any():
            continue
        out = values[index]
        out[inside] = 0
        mesh.edges.foreach_set(name, out)
    for attribute in list(source.attributes):
        if attribute.domain != "EDGE" or attribute.name in _OWN or attribute.name.startswith(".") or \
                attribute.data_type not in ATTRIBUTE_FIELDS:
            continue
        values = read_attribute(attribute, len(source.edges))
        out = values[index]
        out[inside] = 0
        target = mesh.attributes.get(attribute.name) or mesh.attributes.new(attribute.name, attribute.data_type, "EDGE")
        field, _ = ATTRIBUTE_FIELDS[attribute.data_type]
        target.data.foreach_set(field, out.astype(values.dtype).ravel())


def _read_group_weights(obj, mesh):
    """Vertex-group names of `obj` and the weights of `mesh`'s vertices, (V, G); None without groups."""
    names = [g.name for g in obj.vertex_groups]
    if not names:
        return names, None
    dense = np.zeros((len(mesh.vertices), len(names)))
    for v in mesh.vertices:
        for membership in v.groups:
            if membership.group < len(names):
                dense[v.index, membership.group] = membership.weight
    return names, (dense if dense.any() else None)


def _layout_vertex_sources(layout_mesh):
    """Per vertex of the split mesh: the input triangle it lies in (its 3 input vertices) and its
    barycentric weights there, from the per-corner ones the native side reports."""
    triangles = np.asarray(layout_mesh["triangles"]).ravel()
    count = len(layout_mesh["vertices"])
    vertices, weights = np.zeros((count, 3), dtype=np.int64), np.zeros((count, 3))
    vertices[triangles] = np.repeat(np.asarray(layout_mesh["source_vertices"]), 3, axis=0)
    weights[triangles] = np.asarray(layout_mesh["source_weights"]).reshape(-1, 3)
    return vertices, weights


def _write_group_weights(obj, names, dense, sources):
    """The weights interpolated onto the vertices of obj's (new) mesh, groups by name; `sources`:
    per vertex the input triangle it lies in and its weights there."""
    if dense is None:
        return
    vertices, weights = (np.asarray(a) for a in sources)
    per_vertex = np.einsum("vk,vkg->vg", weights, dense[vertices])
    for i, name in enumerate(names):
        group = obj.vertex_groups.get(name) or obj.vertex_groups.new(name=name)
        for v in np.nonzero(per_vertex[:, i] > 0)[0].tolist():
            group.add([v], float(per_vertex[v, i]), "REPLACE")


def _read_shape_keys(mesh):
    """The mesh's shape keys, reference first: (settings, positions (V,3)) per key; [] without."""
    keys = mesh.shape_keys
    if keys is None:
        return []
    read = []
    for block in keys.key_blocks:
        co = np.empty(len(block.data) * 3, dtype=np.float64)
        block.data.foreach_get("co", co)
        settings = {"name": block.name, "relative_key": block.relative_key.name, "value": block.value,
                    "slider_min": block.slider_min, "slider_max": block.slider_max, "mute": block.mute,
                    "vertex_group": block.vertex_group, "interpolation": block.interpolation}
        read.append((settings, co.reshape(-1, 3)))
    return read


def _write_shape_keys(obj, keys, sources):
    """The shape keys onto obj's (new) mesh: every vertex lies in a source triangle (`sources`: per
    vertex its input vertices and weights), and a key moves it as it moves the triangle's corners."""
    if not keys:
        return
    vertices, weights = (np.asarray(a) for a in sources)
    blocks = []
    for settings, positions in keys:
        moved = np.einsum("vk,vkc->vc", weights, positions[vertices])
        block = obj.shape_key_add(name=settings["name"], from_mix=False)
        block.data.foreach_set("co", moved.astype(np.float32).ravel())
        blocks.append(block)
    for block, (settings, _) in zip(blocks, keys):
        block.relative_key = obj.data.shape_keys.key_blocks.get(settings["relative_key"], blocks[0])
        for name in ("slider_min", "slider_max", "value", "mute", "vertex_group", "interpolation"):
            setattr(block, name, settings[name])


def apply_layout(obj, layout_mesh, output="IN_PLACE", uv_mode="PER_PATCH", source_mesh=None):
    """Writes the layout: replaces `obj`'s mesh (IN_PLACE) or makes `<name>_QuadLayout` (NEW_OBJECT).
    `source_mesh` is the mesh the layout was computed from (obj.data unless modifiers were used).
    Returns the object holding the layout."""
    source = source_mesh if source_mesh is not None else obj.data
    names, dense = _read_group_weights(obj, source)
    keys = _read_shape_keys(source)
    if output == "IN_PLACE":
        old = obj.data
        old_name = old.name
        mesh = build_layout_mesh(source, layout_mesh, old_name, uv_mode)
        obj.data = mesh  # nothing of the user's was touched before this line; undo restores the old mesh
        if old.users == 0 and not old.use_fake_user:
            bpy.data.meshes.remove(old)
            mesh.name = old_name
        sources = _layout_vertex_sources(layout_mesh)
        _write_group_weights(obj, names, dense, sources)
        _write_shape_keys(obj, keys, sources)
        return obj
    name = _remove_previous(obj)
    layout = _object_beside(obj, name, build_layout_mesh(source, layout_mesh, name, uv_mode))
    sources = _layout_vertex_sources(layout_mesh)
    _write_group_weights(layout, names, dense, sources)
    _write_shape_keys(layout, keys, sources)
    return layout


def apply_quad_mesh(obj, quad_mesh, source_mesh=None):
    """Makes `<name>_QuadMesh` beside `obj` (replacing the one an earlier run made): the layout's quad
    mesh, each patch a grid of quads, with the UV map "QuadLayout" (each patch's unit square), the
    face attribute "quad_patch", a corner colour per patch and seams on the patch boundaries. Each
    quad takes the material and smooth flag of the face of `source_mesh` (the mesh laid out; obj's
    own by default) under its centre, and its vertices the vertex groups and shape keys interpolated
    in the source triangles they lie in."""
    source = source_mesh if source_mesh is not None else obj.data
    name = _remove_previous(obj, QUAD_MESH_SUFFIX)
    vertices = np.asarray(quad_mesh["vertices"], dtype=np.float64)
    quads = np.asarray(quad_mesh["quads"], dtype=np.int32).reshape(-1, 4)
    patch = np.asarray(quad_mesh["patch"], dtype=np.int32)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.astype(np.float32).ravel())
    mesh.loops.add(4 * len(quads))
    mesh.loops.foreach_set("vertex_index", quads.ravel())
    _add_polygons(mesh, np.full(len(quads), 4, dtype=np.int32))
    uv = mesh.uv_layers.new(name=LAYOUT_UV)
    uv.data.foreach_set("uv", np.asarray(quad_mesh["uv"], dtype=np.float32).ravel())
    mesh.attributes.new("quad_patch", "INT", "FACE").data.foreach_set("value", patch)
    _add_patch_colors(mesh, np.repeat(patch, 4))
    source_face = np.asarray(quad_mesh.get("source_face", np.full(len(quads), -1)), dtype=np.int64)
    for material in source.materials:
        mesh.materials.append(material)
    if len(source.polygons) and len(quads):
        under = np.clip(source_face, 0, len(source.polygons) - 1)  # (-1: no face under it, none on a sound mesh)
        for field, dtype in (("material_index", np.int32), ("use_smooth", bool)):
            values = np.empty(len(source.polygons), dtype=dtype)
            source.polygons.foreach_get(field, values)
            mesh.polygons.foreach_set(field, values[under])
    # Seams where the two quads of an edge lie in different patches.
    edge_of_loop = np.empty(4 * len(quads), dtype=np.int64)
    mesh.loops.foreach_get("edge_index", edge_of_loop)
    lowest = np.full(len(mesh.edges), np.iinfo(np.int32).max, dtype=np.int64)
    highest = np.full(len(mesh.edges), -1, dtype=np.int64)
    np.minimum.at(lowest, edge_of_loop, np.repeat(patch, 4))
    np.maximum.at(highest, edge_of_loop, np.repeat(patch, 4))
    mesh.edges.foreach_set("use_seam", lowest != highest)
    mesh.validate(clean_customdata=False)
    made = _object_beside(obj, name, mesh)
    sources = (quad_mesh["source_vertices"], quad_mesh["source_weights"])
    names, dense = _read_group_weights(obj, source)
    _write_group_weights(made, names, dense, sources)
    _write_shape_keys(made, _read_shape_keys(source), sources)
    return made


def _object_beside(obj, name, mesh):
    """A new object `name` of `mesh` where `obj` is (its matrix, its collections), marked as ours for
    _remove_previous."""
    made = bpy.data.objects.new(name, mesh)
    made["quadmatch_layout_of"] = obj.name
    made.matrix_world = obj.matrix_world.copy()
    for collection in obj.users_collection:
        collection.objects.link(made)
    return made
