"""Add-on tests inside headless Blender (run through run_in_blender.py by CTest).
Arguments after '--': the add-on zip, then optionally the shared meshes folder."""

import sys
import unittest
from pathlib import Path

import bpy

ARGS = sys.argv[sys.argv.index("--") + 1:]
ZIP = Path(ARGS[0])
SHARED = Path(ARGS[1]) if len(ARGS) > 1 else None


def fresh_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def make_active(obj):
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)


def fingerprint(obj):
    from quadmatch.mesh_io import mesh_fingerprint

    return mesh_fingerprint(obj.data)


def run_operator():
    return bpy.ops.mesh.quadmatch_layout()


class AddonTests(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        bpy.ops.preferences.addon_install(filepath=str(ZIP), overwrite=True)
        bpy.ops.preferences.addon_enable(module="quadmatch")

    def setUp(self):
        fresh_scene()
        import addon_utils

        if not addon_utils.check("quadmatch")[1]:
            bpy.ops.preferences.addon_enable(module="quadmatch")

    def last_stats(self):
        import json

        return json.loads(bpy.context.scene.quadmatch_last_run.stats_json)

    def test_uv_sphere_runs_and_mesh_is_unchanged(self):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
        obj = bpy.context.active_object
        before = fingerprint(obj)
        self.assertEqual(run_operator(), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["field"]["index_sum4"], 8)
        self.assertEqual(fingerprint(obj), before)

    def test_torus(self):
        bpy.ops.mesh.primitive_torus_add()
        obj = bpy.context.active_object
        before = fingerprint(obj)
        try:
            result = run_operator()
        except RuntimeError as exc:
            # No singularity: one regular vertex gets 4 ports, and its isolines rarely close exactly, so
            # the matching can fail. It must say so, specifically, and leave the mesh alone.
            self.assertIn("no layout", str(exc))
            self.assertIn("port", str(exc))
            result = None
        self.assertEqual(self.last_stats()["field"]["index_sum4"], 0)
        self.assertIn(result, (None, {"FINISHED"}))
        self.assertEqual(fingerprint(obj), before)

    def test_cube_with_marked_sharp_edges(self):
        bpy.ops.mesh.primitive_cube_add()
        obj = bpy.context.active_object
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.mesh.subdivide(number_cuts=3)
        bpy.ops.mesh.select_all(action="DESELECT")
        bpy.ops.object.mode_set(mode="OBJECT")
        for edge in obj.data.edges:
            a, b = (obj.data.vertices[i].co for i in edge.vertices)
            mid = (a + b) / 2
            edge.use_edge_sharp = sum(abs(abs(c) - 1) < 1e-6 for c in mid) >= 2
        self.assertEqual(sum(e.use_edge_sharp for e in obj.data.edges), 12 * 4)
        self.assertEqual(run_operator(), {"FINISHED"})
        field = self.last_stats()["field"]
        self.assertEqual(field["count"], 8)
        self.assertTrue(all(s["valence"] == 3 for s in field["singularities"]))
        self.assertEqual(field["sharp_edges"], 48)
        # The layout comes back as a new object: split mesh, 6 patches, seams on the 12 cube edges.
        layout = bpy.data.objects.get(obj.name + "_QuadLayout")
        self.assertIsNotNone(layout)
        mesh = layout.data
        patches = [0] * len(mesh.polygons)
        mesh.attributes["quad_patch"].data.foreach_get("value", patches)
        self.assertEqual(len(set(patches)), 6)
        self.assertIn("QuadLayout", mesh.uv_layers)
        seams = [e for e in mesh.edges if e.use_seam]
        for edge in seams:  # every seam lies on a cube edge
            mid = (mesh.vertices[edge.vertices[0]].co + mesh.vertices[edge.vertices[1]].co) / 2
            self.assertGreaterEqual(sum(abs(abs(c) - 1) < 1e-5 for c in mid), 2)
        self.assertEqual(len(seams), 12 * 4)
        uvs = [0.0] * (2 * len(mesh.loops))
        mesh.uv_layers["QuadLayout"].data.foreach_get("uv", uvs)
        self.assertTrue(all(-1e-6 <= u <= 1 + 1e-6 for u in uvs))
        for poly in mesh.polygons:  # UVs not flipped
            a, b, c = (mesh.uv_layers["QuadLayout"].data[i].uv for i in poly.loop_indices)
            self.assertGreater((b - a).cross(c - a), 0)
        self.assertFalse(self.last_stats()["reused_graph"])
        # Running again with another alpha re-solves on the kept graph and replaces the result object.
        make_active(obj)
        self.assertEqual(bpy.ops.mesh.quadmatch_layout(alpha=1.0), {"FINISHED"})
        self.assertTrue(self.last_stats()["reused_graph"])
        self.assertEqual(sum(o.name.startswith(obj.name + "_QuadLayout") for o in bpy.data.objects), 1)

    def test_suzanne_triangulated_is_reported_and_unchanged(self):
        import bmesh

        bpy.ops.mesh.primitive_monkey_add()
        obj = bpy.context.active_object
        bm = bmesh.new()
        bm.from_mesh(obj.data)
        bmesh.ops.triangulate(bm, faces=bm.faces[:], quad_method="BEAUTY", ngon_method="BEAUTY")
        bm.to_mesh(obj.data)
        bm.free()
        before = fingerprint(obj)
        with self.assertRaises(RuntimeError) as ctx:
            run_operator()
        # Triangulated Suzanne has two triangles on the same three vertices where its edge has 4 faces;
        # intake names the duplicate pair (the root cause) before the non-manifold edge it makes.
        message = str(ctx.exception)
        self.assertTrue("duplicates" in message or "non-manifold" in message, message)
        self.assertIn("face", message)
        self.assertEqual(fingerprint(obj), before)

    def test_cancelled_job_leaves_mesh_unchanged(self):
        from quadmatch import mesh_io, native
        from quadmatch.core.job import LayoutJob

        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=4)
        obj = bpy.context.active_object
        before = fingerprint(obj)
        module = native.load()
        job = LayoutJob(module, *mesh_io.read_mesh(obj.data), {})
        job.cancel()
        job.run_here()
        self.assertIsInstance(job.error, module.CancelledError)
        self.assertEqual(fingerprint(obj), before)

    def test_threaded_job_reports_progress(self):
        from quadmatch import mesh_io, native
        from quadmatch.core.job import LayoutJob

        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=5)
        job = LayoutJob(native.load(), *mesh_io.read_mesh(bpy.context.active_object.data), {}).start()
        job._thread.join(60)
        self.assertTrue(job.done)
        self.assertIsNone(job.error)
        stages = []
        while not job.events.empty():
            stages.append(job.events.get_nowait()[0])
        self.assertIn("field", stages)

    @unittest.skipUnless(SHARED and (SHARED / "rockerarm_2500.obj").exists(), "shared meshes not present")
    def test_imported_shared_mesh(self):
        if hasattr(bpy.ops.wm, "obj_import"):
            bpy.ops.wm.obj_import(filepath=str(SHARED / "rockerarm_2500.obj"))
        else:
            bpy.ops.import_scene.obj(filepath=str(SHARED / "rockerarm_2500.obj"))
        obj = bpy.context.selected_objects[0]
        make_active(obj)
        self.assertEqual(run_operator(), {"FINISHED"})
        stats = self.last_stats()
        self.assertEqual(stats["input"]["genus"], 1)
        self.assertEqual(stats["field"]["index_sum4"], 0)

    def test_zz_disable_enable_twice_leaks_nothing(self):
        for _ in range(2):
            bpy.ops.preferences.addon_disable(module="quadmatch")
            self.assertFalse(hasattr(bpy.types, "QUADMATCH_PT_main"))
            self.assertFalse(hasattr(bpy.types.Scene, "quadmatch_last_run"))
            bpy.ops.preferences.addon_enable(module="quadmatch")
            self.assertTrue(hasattr(bpy.types, "QUADMATCH_PT_main"))


if __name__ == "__main__":
    result = unittest.main(argv=["blender"], exit=False, verbosity=2).result
    sys.exit(0 if result.wasSuccessful() else 1)
