"""Before a layout, on request: the flat triangles of the mesh the layout reads (a copy, never the
user's own) made better shaped by Blender's Beautify Faces, on the edges where that changes neither
the shape nor any of the user's data.

Why: the layout's curves are straight in the parameterization, which is linear on each triangle. On
long slivers with an angle near 180 degrees (text converted to a mesh, CAD exports) they come out
jagged, and the cross field gets singularities there that the surface does not call for. Blender's
manual shows Beautify Faces on exactly such a text. Text "QM" (extruded, merged by distance): 106
patches with jagged curves on its caps, 60 with clean ones after it. Not the default: on 26 CAD
parts (edges above 45 degrees sharp) it gave fewer patches in 8 (Fandisk 182 -> 130), more in 8
(Rotor 36 -> 58) and the same in 10, all valid both ways."""

import numpy as np

from .mesh_io import ATTRIBUTE_FIELDS, edge_flags, read_attribute

# Two triangles count as one plane within a hundredth of a degree: the rotation then moves the
# surface by less than 1e-4 of the edge's length.
_FLAT_COSINE = np.cos(np.radians(0.01))
# Attributes whose names start with "." are Blender's own bookkeeping or view state (selection,
# hiding, UV pins), which must not change a layout; but for the face sets of 3.x (seams and the rest
# are read as such).
_HIDDEN_KEPT = (".sculpt_face_set",)


def _values(collection, field, count, width, dtype=np.float64):
    values = np.empty(count * width, dtype=dtype)
    if count:
        collection.foreach_get(field, values)
    return values.reshape(count, width)


def _attributes(mesh, domain):
    """The values, (count, width), of the mesh's generic attributes on this domain."""
    for attribute in mesh.attributes:
        hidden = attribute.name.startswith(".") and attribute.name not in _HIDDEN_KEPT
        if attribute.domain == domain and not hidden and attribute.data_type in ATTRIBUTE_FIELDS:
            yield read_attribute(attribute, len(attribute.data))


def _corner_values(mesh):
    """Every per-corner value the rotation must keep continuous: UV maps, corner attributes and, with
    custom normals, the corner normals."""
    for layer in mesh.uv_layers:
        yield _values(layer.data, "uv", len(mesh.loops), 2)
    yield from _attributes(mesh, "CORNER")
    if getattr(mesh, "has_custom_normals", False):
        if hasattr(mesh, "calc_normals_split"):  # 3.x: corner normals are computed on request
            mesh.calc_normals_split()
            yield _values(mesh.loops, "normal", len(mesh.loops), 3)
        else:
            yield _values(mesh.corner_normals, "vector", len(mesh.loops), 3)


def _triangle_normals(points, corners):
    n = np.cross(points[corners[:, 1]] - points[corners[:, 0]], points[corners[:, 2]] - points[corners[:, 0]])
    length = np.linalg.norm(n, axis=1)
    return n / np.where(length > 0, length, 1.0)[:, None], length > 0


def flippable_edges(mesh):
    """Indices of the edges Beautify may rotate: an edge of exactly two triangles, oriented alike, in
    one plane in the mesh and in every shape key, with the same material, smooth flag and face
    attributes; not marked (seam, sharp, crease, bevel weight, any edge attribute off its default);
    and with every corner value (UV maps, colours, custom normals) the same on both sides at both ends."""
    n_edges, n_loops = len(mesh.edges), len(mesh.loops)
    totals = _values(mesh.polygons, "loop_total", len(mesh.polygons), 1, np.int32)[:, 0]
    starts = _values(mesh.polygons, "loop_start", len(mesh.polygons), 1, np.int32)[:, 0]
    loop_edge = _values(mesh.loops, "edge_index", n_loops, 1, np.int32)[:, 0]
    loop_vertex = _values(mesh.loops, "vertex_index", n_loops, 1, np.int32)[:, 0]
    loop_face = np.repeat(np.arange(len(mesh.polygons)), totals)
    if n_edges == 0 or not (totals == 3).any():
        return np.zeros(0, dtype=np.int64)
    # Each edge's two loops (edges of two faces only), one per face.
    order = np.argsort(loop_edge, kind="stable")
    count = np.bincount(loop_edge, minlength=n_edges)
    first = np.concatenate(([0], np.cumsum(count)[:-1]))
    edges = np.flatnonzero(count == 2)
    l1, l2 = order[first[edges]], order[first[edges] + 1]
    f1, f2 = loop_face[l1], loop_face[l2]
    keep = (totals[f1] == 3) & (totals[f2] == 3) & (f1 != f2)
    # The next corner in each triangle: a loop's edge runs from its vertex to the next loop's.
    def following(loop, face):
        return starts[face] + (loop - starts[face] + 1) % 3
    n1, n2 = following(l1, f1), following(l2, f2)
    # Oriented alike (l1 and n2 at one end, n1 and l2 at the other): not a face and its duplicate.
    keep &= (loop_vertex[l1] == loop_vertex[n2]) & (loop_vertex[n1] == loop_vertex[l2])
    # One plane, in the mesh and in every shape key.
    triangles = np.flatnonzero(totals == 3)
    corners = np.zeros((len(mesh.polygons), 3), dtype=np.int64)
    corners[triangles] = loop_vertex[starts[triangles][:, None] + np.arange(3)]
    shapes = [_values(mesh.vertices, "co", len(mesh.vertices), 3)]
    if mesh.shape_keys is not None:
        shapes += [_values(block.data, "co", len(mesh.vertices), 3) for block in mesh.shape_keys.key_blocks]
    for points in shapes:
        normals, sound = _triangle_normals(points, corners)
        keep &= sound[f1] & sound[f2] & (np.einsum("ij,ij->i", normals[f1], normals[f2]) >= _FLAT_COSINE)
    # The same face data on both sides.
    for field in ("material_index", "use_smooth"):
        values = _values(mesh.polygons, field, len(mesh.polygons), 1, np.int32 if field == "material_index" else bool)
        keep &= (values[f1] == values[f2]).all(axis=1)
    for values in _attributes(mesh, "FACE"):
        keep &= (values[f1] == values[f2]).all(axis=1)
    # Nothing on the edge itself.
    for name in ("use_seam", "use_edge_sharp"):
        keep &= ~edge_flags(mesh, name)[edges]
    for name in ("crease", "bevel_weight"):  # 3.x properties (4.x: the attributes below)
        if n_edges and hasattr(mesh.edges[0], name):
            keep &= _values(mesh.edges, name, n_edges, 1)[edges, 0] == 0
    for values in _attributes(mesh, "EDGE"):
        keep &= (values[edges] == 0).all(axis=1)
    # Corner values continuous across it at both ends.
    for values in _corner_values(mesh):
        keep &= (values[l1] == values[n2]).all(axis=1) & (values[n1] == values[l2]).all(axis=1)
    return edges[keep]


def beautify_flat_triangles(mesh, candidates=None):
    """Rotates edges of `mesh` (a copy the layout reads) as Beautify Faces does, only its flippable
    ones (`candidates` when given: flippable_edges of it or of the mesh it is a copy of); returns how
    many were rotated."""
    import bmesh

    if candidates is None:
        candidates = flippable_edges(mesh)
    if len(candidates) == 0:
        return 0
    bm = bmesh.new()
    try:
        bm.from_mesh(mesh)
        bm.edges.ensure_lookup_table()
        edges = [bm.edges[int(i)] for i in candidates]
        faces = sorted({face for edge in edges for face in edge.link_faces}, key=lambda face: face.index)
        result = bmesh.ops.beautify_fill(bm, faces=faces, edges=edges)
        rotated = sum(isinstance(element, bmesh.types.BMEdge) for element in result["geom"])
        if rotated:
            bm.to_mesh(mesh)
            mesh.update()
        return rotated
    finally:
        bm.free()
