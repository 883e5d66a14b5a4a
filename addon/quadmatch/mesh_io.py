"""Blender mesh <-> numpy arrays (fast foreach_get with Blender's own dtypes)."""

import numpy as np

# Face-set attribute names: Blender 3.x and 4.x.
FACE_SET_NAMES = (".sculpt_face_set", "sculpt_face_set")
# The attribute types read and written as arrays: foreach_get field and values per element.
ATTRIBUTE_FIELDS = {"FLOAT": ("value", 1), "INT": ("value", 1), "INT8": ("value", 1), "BOOLEAN": ("value", 1),
                    "FLOAT_VECTOR": ("vector", 3), "FLOAT2": ("vector", 2), "FLOAT_COLOR": ("color", 4),
                    "BYTE_COLOR": ("color", 4)}


def read_attribute(attribute, count):
    """A generic attribute's values, (count, width), in the dtype of its type."""
    field, width = ATTRIBUTE_FIELDS[attribute.data_type]
    dtype = bool if attribute.data_type == "BOOLEAN" else (np.int32 if attribute.data_type in ("INT", "INT8")
                                                           else np.float32)
    values = np.empty(count * width, dtype=dtype)
    attribute.data.foreach_get(field, values)
    return values.reshape(count, width)


def _edge_vertices(mesh):
    edge_vertices = np.empty(len(mesh.edges) * 2, dtype=np.int32)
    mesh.edges.foreach_get("vertices", edge_vertices)
    return edge_vertices.reshape(-1, 2)


def edge_flags(mesh, name):
    """Per-edge boolean: `use_edge_sharp` / `use_seam` (3.x properties, 4.x attributes behind them)."""
    flags = np.zeros(len(mesh.edges), dtype=bool)
    if len(mesh.edges):
        mesh.edges.foreach_get(name, flags)
    return flags


def face_boundary_edges(mesh, face_values):
    """Edges whose two faces carry different values (material index, face set)."""
    if len(mesh.edges) == 0:
        return np.zeros(0, dtype=bool)
    polygon_of_loop = np.repeat(np.arange(len(mesh.polygons)), _loop_totals(mesh))
    loop_edges = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("edge_index", loop_edges)
    values = np.asarray(face_values)[polygon_of_loop]
    low = np.full(len(mesh.edges), np.iinfo(np.int64).max, dtype=np.int64)
    high = np.full(len(mesh.edges), np.iinfo(np.int64).min, dtype=np.int64)
    np.minimum.at(low, loop_edges, values)
    np.maximum.at(high, loop_edges, values)
    return low != high


def _loop_totals(mesh):
    totals = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    return totals


def face_sets(mesh):
    for name in FACE_SET_NAMES:
        attribute = mesh.attributes.get(name)
        if attribute is not None and attribute.domain == "FACE":
            values = np.empty(len(mesh.polygons), dtype=np.int32)
            attribute.data.foreach_get("value", values)
            return values
    return None


def read_mesh(mesh, use_sharp=True, use_seams=False, use_material_boundaries=False, use_face_sets=False):
    """Vertices (N,3) float32, faces as (sizes, indices) int32, constraint edges (K,2) int32: marked
    sharp edges, plus seams, material boundaries and face-set boundaries when asked for."""
    n_vertices = len(mesh.vertices)
    vertices = np.empty(n_vertices * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    sizes = _loop_totals(mesh)
    indices = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", indices)
    constrained = np.zeros(len(mesh.edges), dtype=bool)
    if use_sharp:
        constrained |= edge_flags(mesh, "use_edge_sharp")
    if use_seams:
        constrained |= edge_flags(mesh, "use_seam")
    if use_material_boundaries and len(mesh.polygons):
        materials = np.empty(len(mesh.polygons), dtype=np.int32)
        mesh.polygons.foreach_get("material_index", materials)
        constrained |= face_boundary_edges(mesh, materials)
    if use_face_sets:
        sets = face_sets(mesh)
        if sets is not None:
            constrained |= face_boundary_edges(mesh, sets)
    if len(mesh.edges):
        # Only edges of faces: a loose edge marked sharp (or, having no face, counted as a material
        # boundary) constrains nothing, and the core refuses edges at vertices no face uses.
        loop_edges = np.empty(len(mesh.loops), dtype=np.int32)
        mesh.loops.foreach_get("edge_index", loop_edges)
        of_faces = np.zeros(len(mesh.edges), dtype=bool)
        of_faces[loop_edges] = True
        constrained &= of_faces
    sharp = _edge_vertices(mesh)[constrained] if len(mesh.edges) else np.zeros((0, 2), dtype=np.int32)
    return vertices.reshape(-1, 3), (sizes, indices), sharp


def shape_transform(matrix_world):
    """The object's linear part (3x3) when it changes the shape (non-uniform scale or shear), else
    None: the layout is of the shape the user sees, and a rotation, mirror or uniform scale changes
    no layout. None too when it flattens the object (a zero scale)."""
    linear = np.array([[matrix_world[i][j] for j in range(3)] for i in range(3)], dtype=np.float64)
    singular = np.linalg.svd(linear, compute_uv=False)
    if singular[-1] <= 1e-9 * singular[0] or singular[-1] >= (1 - 1e-6) * singular[0]:
        return None
    return linear


def read_uv_map(mesh, name):
    """A UV map's coordinates per face corner (loop order), (L,2) float64; KeyError naming the maps there are."""
    layer = mesh.uv_layers.get(name)
    if layer is None:
        names = ", ".join(f"'{uv.name}'" for uv in mesh.uv_layers) or "none"
        raise KeyError(f"QuadMatch: the mesh has no UV map '{name}' (it has: {names}); "
                       "clear 'Parameterization UV map' to compute a parameterization")
    uv = np.empty(len(mesh.loops) * 2, dtype=np.float32)
    layer.data.foreach_get("uv", uv)
    return uv.reshape(-1, 2).astype(np.float64)


def mesh_fingerprint(mesh):
    """Counts plus a hash of the positions: proves a mesh was left unchanged."""
    vertices = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    return (len(mesh.vertices), len(mesh.edges), len(mesh.polygons), hash(vertices.tobytes()))
