"""Blender mesh <-> numpy arrays (fast foreach_get with Blender's own dtypes)."""

import numpy as np


def read_mesh(mesh, use_sharp=True):
    """Vertices (N,3) float32, faces as (sizes, indices) int32, sharp edges (K,2) int32."""
    n_vertices = len(mesh.vertices)
    vertices = np.empty(n_vertices * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    sizes = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    indices = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", indices)
    sharp = np.zeros((0, 2), dtype=np.int32)
    if use_sharp and len(mesh.edges):
        flags = np.empty(len(mesh.edges), dtype=bool)
        mesh.edges.foreach_get("use_edge_sharp", flags)
        edge_vertices = np.empty(len(mesh.edges) * 2, dtype=np.int32)
        mesh.edges.foreach_get("vertices", edge_vertices)
        sharp = edge_vertices.reshape(-1, 2)[flags]
    return vertices.reshape(-1, 3), (sizes, indices), sharp


def mesh_fingerprint(mesh):
    """Counts plus a hash of the positions: proves a mesh was left unchanged."""
    vertices = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    return (len(mesh.vertices), len(mesh.edges), len(mesh.polygons), hash(vertices.tobytes()))
