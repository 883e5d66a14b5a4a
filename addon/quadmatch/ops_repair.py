"""Repair Mesh for Layout: the safe fixes for what QuadMatch's intake rejects, with Blender's own
bmesh operators, as one undoable step that reports what it changed. Offered by the layout
operator's error report when the input has one of these defects."""

import bpy

# Intake messages that this operator can fix (substrings of the native InputError text).
REPAIRABLE = ("duplicates", "non-manifold edge", "non-manifold vertex", "zero area", "side of zero length",
              "inconsistent", "repeated vertex")


def repair_hint(message):
    """The suffix added to an intake error the repair operator can fix ('' otherwise)."""
    if any(key in message for key in REPAIRABLE):
        return " - or run 'Repair Mesh for Layout' (QuadMatch panel) and try again"
    return ""


def repair_mesh(mesh):
    """Returns a dict of counts of what was fixed."""
    import bmesh

    bm = bmesh.new()
    bm.from_mesh(mesh)
    done = {}
    # Faces on the same vertex set: keep the first, unless an edge of theirs has two other faces (a
    # flap of no volume folded onto a surface edge: triangulated Suzanne has one); then none. One
    # kept there would still make that edge non-manifold, and the split below would cut it off as a
    # lone triangle that no quad layout covers.
    groups = {}
    for face in bm.faces:
        groups.setdefault(frozenset(v.index for v in face.verts), []).append(face)
    duplicates = []
    for faces in groups.values():
        if len(faces) < 2:
            continue
        group = set(faces)
        flap = any(sum(f not in group for f in edge.link_faces) >= 2 for edge in faces[0].edges)
        duplicates += faces if flap else faces[1:]
    if duplicates:
        bmesh.ops.delete(bm, geom=duplicates, context="FACES_ONLY")
        done["duplicate faces deleted"] = len(duplicates)
    before = len(bm.faces)
    # Degenerate up to a millionth of the size: a Boolean's slivers (a cube minus a sphere has a
    # triangle 5e-7 across on a 2 m cube) are below what the intake takes as an area, and above 1e-9.
    if bm.verts:
        lo = [min(v.co[k] for v in bm.verts) for k in range(3)]
        hi = [max(v.co[k] for v in bm.verts) for k in range(3)]
        diagonal = sum((b - a) ** 2 for a, b in zip(lo, hi)) ** 0.5
    else:
        diagonal = 0.0
    vertices_before = len(bm.verts)
    bmesh.ops.dissolve_degenerate(bm, dist=max(1e-9, 1e-6 * diagonal), edges=bm.edges[:])
    if len(bm.faces) != before:
        done["degenerate faces dissolved"] = before - len(bm.faces)
    if len(bm.verts) != vertices_before:  # (an n-gon's side of zero length collapses, the n-gon stays)
        done["vertices at one point merged"] = vertices_before - len(bm.verts)
    loose = [e for e in bm.edges if not e.link_faces]
    if loose:
        bmesh.ops.delete(bm, geom=loose, context="EDGES")
        done["loose edges deleted"] = len(loose)
    nonmanifold = [e for e in bm.edges if len(e.link_faces) > 2]
    if nonmanifold:
        bmesh.ops.split_edges(bm, edges=nonmanifold)
        done["non-manifold edges split"] = len(nonmanifold)
    bowties = [v for v in bm.verts if v.link_faces and not v.is_manifold and not v.is_boundary]
    if bowties:
        bmesh.ops.split_edges(bm, edges=list({e for v in bowties for e in v.link_edges}), verts=bowties,
                              use_verts=True)
        done["non-manifold vertices split"] = len(bowties)
    unused = [v for v in bm.verts if not v.link_faces]
    if unused:
        bmesh.ops.delete(bm, geom=unused, context="VERTS")
        done["unused vertices deleted"] = len(unused)
    bmesh.ops.recalc_face_normals(bm, faces=bm.faces[:])
    bm.to_mesh(mesh)
    bm.free()
    mesh.update()
    return done


class QUADMATCH_OT_repair(bpy.types.Operator):
    """Fix what stops a layout: delete duplicate and degenerate faces, split non-manifold edges and
    vertices, make the normals consistent (one undo step)"""

    bl_idname = "mesh.quadmatch_repair"
    bl_label = "Repair Mesh for Layout"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        from .ops_generate import active_mesh_in_object_mode  # (ops_generate imports this module)

        return active_mesh_in_object_mode(cls, context)

    def execute(self, context):
        done = repair_mesh(context.active_object.data)
        if done:
            self.report({"INFO"}, "QuadMatch repair: " + ", ".join(f"{n} {what}" for what, n in done.items()))
        else:
            self.report({"INFO"}, "QuadMatch repair: nothing to fix")
        return {"FINISHED"}


classes = (QUADMATCH_OT_repair,)

register, unregister = bpy.utils.register_classes_factory(classes)
